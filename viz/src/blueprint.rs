//! The default layout: the 3-D scene beside the plots, the event log below the plots.

use crate::paths;
use rerun::blueprint::components::PlayState;
use rerun::blueprint::{
    Blueprint, Horizontal, Spatial3DView, Tabs, TextLogView, TimePanel, TimeSeriesView, Vertical,
};

fn series(name: &str, origin: &str) -> rerun::blueprint::ContainerLike {
    TimeSeriesView::new(name).with_origin(origin).into()
}

/// 3-D view of `world/` (visual geometry only) on the left; on the right, tabs of time series
/// (CoM, ICP, base height, torso, foot forces, QP) over tabs of joint series (q, qd, τ) and the
/// text log. The time panel is on `sim_time`, following the latest data.
pub fn default_blueprint() -> Blueprint {
    let s = |p: &str| format!("/{}/{p}", paths::SERIES);
    let j = |p: &str| format!("/{}/{p}", paths::JOINTS);
    Blueprint::new(Horizontal::new([
        Spatial3DView::new("robot")
            .with_origin(format!("/{}", paths::WORLD))
            .with_contents([
                format!("+ /{}/**", paths::WORLD),
                format!("- /{}/draco3/collision_geometries/**", paths::WORLD),
                format!("- /{}/draco3/collision_geometries/**", paths::TRUTH_ROBOT),
            ])
            .into(),
        Vertical::new([
            Tabs::new([
                series("CoM", &s("com")),
                series("ICP", &s("icp")),
                series("base height", &s("base_height")),
                series("torso rpy", &s("torso_rpy")),
                series("foot forces", &s("foot_force")),
                series("QP", &s("qp")),
            ])
            .into(),
            Tabs::new([
                series("q", &j("q")),
                series("qd", &j("qd")),
                series("tau", &j("tau")),
                series("tau cmd", &j("tau_cmd")),
                TextLogView::new("events")
                    .with_origin(format!("/{}", paths::LOG))
                    .into(),
            ])
            .into(),
        ])
        .into(),
    ]))
    .with_auto_views(false)
    .with_time_panel(
        TimePanel::new()
            .with_timeline("sim_time")
            .with_play_state(PlayState::Following),
    )
}
