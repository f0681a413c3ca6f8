//! LCM messages → rerun entities. One [`Logger`] serves the live node and the `.lcmlog`
//! converter, so both write the same rows for the same messages: every decision (what to log,
//! the frame rate of the 3-D scene) depends on message contents only, never on wall time.

mod joints;

use crate::geometry::{center_of_pressure, convex_hull, Trail};
use crate::paths::{JOINTS, LOG, SERIES, WORLD};
use crate::robot::RobotFrames;
use crate::series::SeriesBuffer;
use lcmtypes::channels;
use lcmtypes::draco::{
    bridge_status_t, command_t, plan_t, sensors_t, sim_ctrl_t, sim_truth_t, state_t, user_cmd_t,
    wbc_t,
};
use lcmtypes::Message;
use model::{BaseKind, Data, Model};
use nalgebra::{Quaternion, UnitQuaternion};
use rerun::{RecordingStream, TextLogLevel};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// What the logger draws and how often.
#[derive(Debug, Clone)]
pub struct LoggerOptions {
    /// The robot's URDF (`draco3/draco3.urdf` of the robot directory).
    pub urdf: PathBuf,
    /// Rate of the 3-D scene (robot poses, points, arrows) in robot time [Hz]; the time
    /// series are logged at the rate the messages come.
    pub frame_rate_hz: f64,
    /// Length of the CoM/ICP trails [s].
    pub trail_s: f64,
    /// Half length and half width of a sole, for footstep boxes and the support polygon [m]
    /// (display only; the WBC's contact size lives in `wbc.toml`).
    pub foot_half_size: [f64; 2],
    /// Terrain boxes on the ground, world frame (docs/draco3.md "Terrain"; none: flat).
    pub terrain: Vec<planner::Block>,
}

impl LoggerOptions {
    /// DRACO 3 of a robot directory, the scene at 60 Hz, 2 s trails.
    pub fn draco3(dir: &model::RobotDir) -> Self {
        LoggerOptions {
            urdf: dir.urdf(),
            frame_rate_hz: 60.0,
            trail_s: 2.0,
            foot_half_size: [0.09, 0.04],
            terrain: Vec::new(),
        }
    }
}

/// Message counts: what came in, what could not be decoded (counted and dropped), and the
/// samples missing from the numbered 1 kHz streams (`seq` gaps: messages lost on the way).
#[derive(Debug, Clone, Default)]
pub struct Stats {
    /// Messages handled, per channel.
    pub per_channel: BTreeMap<String, u64>,
    /// Messages that failed to decode on a known channel.
    pub decode_failures: u64,
    /// Messages on channels the logger does not draw.
    pub ignored: u64,
    /// Missing `seq` numbers on DRACO_SENSORS, DRACO_STATE, DRACO_WBC and DRACO_SIM_TRUTH.
    pub seq_gaps: u64,
}

impl Stats {
    /// All messages handled.
    pub fn received(&self) -> u64 {
        self.per_channel.values().sum()
    }
}

/// Index of a numbered stream in the logger's per-stream state.
#[derive(Clone, Copy)]
enum Stream {
    Sensors = 0,
    State = 1,
    Wbc = 2,
    Truth = 3,
}

use model::description::FEET as SOLES;
/// Force below which a foot is drawn unloaded [N].
const LOADED_N: f64 = 20.0;
/// Arrow length per newton [m/N].
const ARROW_M_PER_N: f64 = 1e-3;

/// Turns LCM messages into rerun entities (see the crate docs for the layout).
pub struct Logger {
    rec: RecordingStream,
    opts: LoggerOptions,
    model: Model,
    data: Data,
    qfull: Vec<f64>,
    sole_frames: [model::FrameId; 2],
    estimated: RobotFrames,
    truth: Option<RobotFrames>,
    period_us: i64,
    next_frame: [i64; 4],
    last_seq: [Option<i64>; 4],
    tick: i64,
    q_enc: [f64; 27],
    soles_est: Option<[[f64; 3]; 2]>,
    trails: [Trail; 4],
    /// The controller state last logged: its id and name.
    wbc_state: Option<(i32, String)>,
    bridge: Option<(i8, i32)>,
    stats: Stats,
    series: SeriesBuffer,
    secs: f64,
}

fn rpy(q_wxyz: &[f64; 4]) -> [f64; 3] {
    let [w, x, y, z] = *q_wxyz;
    let (r, p, y) = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)).euler_angles();
    [r, p, y]
}

fn point(rec: &RecordingStream, path: &str, p: &[f64; 3], rgb: [u8; 3]) -> anyhow::Result<()> {
    rec.log(
        format!("{WORLD}/{path}"),
        &rerun::Points3D::new([p.map(|v| v as f32)])
            .with_radii([0.015])
            .with_colors([rerun::Color::from_rgb(rgb[0], rgb[1], rgb[2])]),
    )?;
    Ok(())
}

/// The terrain's boxes, static, at `world/terrain`.
fn log_terrain(rec: &RecordingStream, blocks: &[planner::Block]) -> anyhow::Result<()> {
    if blocks.is_empty() {
        return Ok(());
    }
    let f = |v: nalgebra::Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
    rec.log_static(
        format!("{WORLD}/terrain"),
        &rerun::Boxes3D::from_centers_and_half_sizes(
            blocks.iter().map(|b| f(b.center())),
            blocks.iter().map(|b| f(b.half_extents())),
        )
        .with_fill_mode(rerun::components::FillMode::Solid)
        .with_colors([rerun::Color::from_rgb(150, 140, 120)]),
    )?;
    Ok(())
}

impl Logger {
    /// A logger writing to `rec`: logs the robot's URDF, the series names and the world's
    /// axes (static) at once.
    pub fn new(rec: RecordingStream, opts: LoggerOptions) -> anyhow::Result<Self> {
        let model = Model::from_urdf_file(&opts.urdf, BaseKind::Floating)?;
        anyhow::ensure!(
            model.joint_names.len() == 27,
            "the viz expects DRACO 3's 27 joints, the URDF has {}",
            model.joint_names.len()
        );
        rec.log_static("/", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
        log_terrain(&rec, &opts.terrain)?;
        let estimated = RobotFrames::estimated(&rec, &opts.urdf, &model.joint_names)?;
        let names = |n: &[&str]| rerun::SeriesLines::new().with_names(n.iter().copied());
        for j in ["q", "qd", "tau", "tau_cmd", "q_des", "tau_ff"] {
            rec.log_static(
                format!("{JOINTS}/{j}"),
                &rerun::SeriesLines::new().with_names(model.joint_names.iter().map(|s| s.as_str())),
            )?;
        }
        for p in [
            "com/des",
            "com/act",
            "com/est",
            "com/truth",
            "icp/des",
            "icp/act",
            "icp/est",
            "cmp/des",
        ] {
            rec.log_static(format!("{SERIES}/{p}"), &names(&["x", "y", "z"]))?;
        }
        for p in ["torso_rpy/des", "torso_rpy/act", "torso_rpy/truth"] {
            rec.log_static(format!("{SERIES}/{p}"), &names(&["roll", "pitch", "yaw"]))?;
        }
        for p in [
            "foot_force/measured",
            "foot_force/qp",
            "foot_force/truth",
            "foot_force/rf_z_max",
            "contact/est",
        ] {
            rec.log_static(format!("{SERIES}/{p}"), &names(&["left", "right"]))?;
        }
        let n_trail = (opts.trail_s * opts.frame_rate_hz).ceil().max(2.0) as usize;
        let frame = |name: &str| {
            model
                .frame_id(name)
                .ok_or_else(|| anyhow::anyhow!("the URDF has no sole frame {name}"))
        };
        let sole_frames = [frame(SOLES[0])?, frame(SOLES[1])?];
        Ok(Logger {
            period_us: (1e6 / opts.frame_rate_hz).round().max(1.0) as i64,
            data: Data::new(&model),
            qfull: model.neutral(),
            sole_frames,
            model,
            estimated,
            truth: None,
            next_frame: [i64::MIN; 4],
            last_seq: [None; 4],
            tick: 0,
            q_enc: [0.0; 27],
            soles_est: None,
            trails: std::array::from_fn(|_| Trail::new(n_trail)),
            wbc_state: None,
            bridge: None,
            stats: Stats::default(),
            series: SeriesBuffer::default(),
            secs: 0.0,
            rec,
            opts,
        })
    }

    /// Counts so far.
    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// The recording (to flush it).
    pub fn recording(&self) -> &RecordingStream {
        &self.rec
    }

    /// Handle one message. Undecodable messages are counted in [`Stats::decode_failures`] and
    /// dropped; the error returned is rerun's (a sink that failed).
    pub fn handle(&mut self, channel: &str, data: &[u8]) -> anyhow::Result<()> {
        match self.stats.per_channel.get_mut(channel) {
            Some(n) => *n += 1,
            None => {
                self.stats.per_channel.insert(channel.to_string(), 1);
            }
        }
        macro_rules! on {
            ($t:ty, $f:ident) => {
                match <$t>::decode(data) {
                    Ok(m) => self.$f(&m),
                    Err(_) => {
                        self.stats.decode_failures += 1;
                        Ok(())
                    }
                }
            };
        }
        match channel {
            channels::SENSORS => on!(sensors_t, on_sensors),
            channels::COMMAND => on!(command_t, on_command),
            channels::STATE => on!(state_t, on_state),
            channels::WBC => on!(wbc_t, on_wbc),
            channels::SIM_TRUTH => on!(sim_truth_t, on_truth),
            channels::PLAN => on!(plan_t, on_plan),
            channels::BRIDGE_STATUS => on!(bridge_status_t, on_bridge),
            channels::USER_CMD => on!(user_cmd_t, on_user),
            channels::SIM_CTRL => on!(sim_ctrl_t, on_sim_ctrl),
            _ => {
                self.stats.ignored += 1;
                Ok(())
            }
        }
    }

    fn set_time(&mut self, utime: i64, seq: Option<(Stream, i64)>) {
        if let Some((s, seq)) = seq {
            let last = &mut self.last_seq[s as usize];
            if let Some(l) = *last {
                if seq > l + 1 {
                    self.stats.seq_gaps += (seq - l - 1) as u64;
                }
            }
            *last = Some(seq);
            self.tick = seq;
        }
        self.secs = utime as f64 * 1e-6;
        self.rec.set_duration_secs("sim_time", self.secs);
        self.rec.set_time_sequence("tick", self.tick);
    }

    /// Whether the 3-D scene of `s` is due at `utime` (frame_rate_hz on the robot's clock).
    fn due(&mut self, s: Stream, utime: i64) -> bool {
        let next = &mut self.next_frame[s as usize];
        if utime + self.period_us < *next {
            *next = i64::MIN; // the clock went back (a reset): start again
        }
        if utime < *next {
            return false;
        }
        *next = (utime.div_euclid(self.period_us) + 1) * self.period_us;
        true
    }

    /// Sole origins for a base pose and joint angles (forward kinematics on our model).
    fn soles(&mut self, pos: &[f64; 3], quat_wxyz: &[f64; 4], q: &[f64]) -> [[f64; 3]; 2] {
        model::set_free_flyer_pose(&mut self.qfull, pos, quat_wxyz);
        self.qfull[7..].copy_from_slice(q);
        model::forward_kinematics(&self.model, &mut self.data, &self.qfull);
        model::update_frame_placements(&self.model, &mut self.data);
        self.sole_frames.map(|id| {
            let p = model::frame_placement(&self.model, &self.data, id).translation;
            [p.x, p.y, p.z]
        })
    }

    /// One row of the scalar series `root/path` at the current message's time.
    fn scalars(&mut self, root: &str, path: &str, values: &[f64]) -> anyhow::Result<()> {
        let entity = format!("{root}/{path}");
        self.series
            .push(&self.rec, &entity, self.tick, self.secs, values)
    }

    /// Send the buffered series and block until the sink has everything.
    pub fn flush(&mut self) -> anyhow::Result<()> {
        self.series.flush(&self.rec)?;
        self.rec.flush_blocking()?;
        Ok(())
    }

    fn text(&self, path: &str, text: String, level: &str) -> anyhow::Result<()> {
        self.rec.log(
            format!("{LOG}/{path}"),
            &rerun::TextLog::new(text).with_level(TextLogLevel::from(level)),
        )?;
        Ok(())
    }

    fn arrows(
        &self,
        path: &str,
        wrenches: [&[f64; 6]; 2],
        soles: [[f64; 3]; 2],
    ) -> anyhow::Result<()> {
        let (mut origins, mut vectors) = (Vec::new(), Vec::new());
        for (w, p) in wrenches.iter().zip(soles) {
            if let Some(c) = center_of_pressure(w, p, LOADED_N) {
                origins.push(c.map(|v| v as f32));
                vectors.push([w[3], w[4], w[5]].map(|v| (v * ARROW_M_PER_N) as f32));
            }
        }
        self.rec.log(
            format!("{WORLD}/{path}"),
            &rerun::Arrows3D::from_vectors(vectors).with_origins(origins),
        )?;
        Ok(())
    }

    fn on_state(&mut self, m: &state_t) -> anyhow::Result<()> {
        self.set_time(m.utime, Some((Stream::State, m.seq)));
        self.scalars(SERIES, "com/est", &m.com_pos)?;
        self.scalars(SERIES, "icp/est", &m.dcm)?;
        self.scalars(SERIES, "base_z/est", &m.base_pos[2..])?;
        let c = m.contact.map(|b| if b { 1.0 } else { 0.0 });
        self.scalars(SERIES, "contact/est", &c)?;
        if !self.due(Stream::State, m.utime) {
            return Ok(());
        }
        let q = self.q_enc;
        self.estimated
            .log(&self.rec, &m.base_pos, &m.base_quat, &q)?;
        self.soles_est = Some(self.soles(&m.base_pos, &m.base_quat, &q));
        point(&self.rec, "com/est", &m.com_pos, [40, 120, 255])?;
        point(&self.rec, "dcm/est", &m.dcm, [255, 150, 0])?;
        self.trail(0, "com/est_trail", m.com_pos)
    }

    fn trail(&mut self, k: usize, path: &str, p: [f64; 3]) -> anyhow::Result<()> {
        self.trails[k].push(p);
        let strip: Vec<[f32; 3]> = self.trails[k].points().collect();
        self.rec.log(
            format!("{WORLD}/{path}"),
            &rerun::LineStrips3D::new([strip]),
        )?;
        Ok(())
    }

    fn on_wbc(&mut self, m: &wbc_t) -> anyhow::Result<()> {
        self.set_time(m.utime, Some((Stream::Wbc, m.seq)));
        if self.wbc_state.as_ref().map(|(id, _)| *id) != Some(m.state) {
            let from = self.wbc_state.replace((m.state, m.state_name.clone()));
            let text = match from {
                Some((_, f)) => format!("state {f} -> {}", m.state_name),
                None => format!("state {}", m.state_name),
            };
            self.text("state", text, TextLogLevel::INFO)?;
        }
        for (p, v) in [
            ("com/des", &m.com_des),
            ("com/act", &m.com_act),
            ("icp/des", &m.icp_des),
            ("icp/act", &m.icp_act),
            ("cmp/des", &m.cmp_des),
        ] {
            self.scalars(SERIES, p, v)?;
        }
        self.scalars(SERIES, "base_height/des", &[m.base_height_des])?;
        self.scalars(SERIES, "base_height/act", &[m.base_height_act])?;
        self.scalars(SERIES, "torso_rpy/des", &rpy(&m.torso_quat_des))?;
        self.scalars(SERIES, "torso_rpy/act", &rpy(&m.torso_quat_act))?;
        self.scalars(
            SERIES,
            "foot_force/qp",
            &[m.lfoot_wrench[5], m.rfoot_wrench[5]],
        )?;
        self.scalars(SERIES, "foot_force/rf_z_max", &m.rf_z_max)?;
        self.scalars(SERIES, "qp/status", &[m.qp_status as f64])?;
        self.scalars(SERIES, "qp/iterations", &[m.qp_iterations as f64])?;
        self.scalars(SERIES, "limits/mode", &[m.limit_mode as f64])?;
        self.scalars(
            SERIES,
            "limits/active",
            &[m.torque_limits_active as f64, m.accel_limits_active as f64],
        )?;
        self.scalars(SERIES, "limits/tau_ratio_max", &[m.tau_ratio_max])?;
        self.scalars(SERIES, "qp/solve_time_us", &[m.qp_time_us])?;
        self.scalars(SERIES, "qp/tick_time_us", &[m.tick_time_us])?;
        self.scalars(JOINTS, "tau_cmd", &m.tau_cmd)?;
        if !self.due(Stream::Wbc, m.utime) {
            return Ok(());
        }
        point(&self.rec, "icp/des", &m.icp_des, [255, 60, 60])?;
        point(&self.rec, "icp/act", &m.icp_act, [255, 200, 0])?;
        point(&self.rec, "cmp/des", &m.cmp_des, [200, 0, 200])?;
        point(&self.rec, "com/des", &m.com_des, [120, 120, 120])?;
        self.trail(1, "icp/act_trail", m.icp_act)?;
        self.trail(2, "icp/des_trail", m.icp_des)?;
        if let Some(soles) = self.soles_est {
            self.arrows("contacts/qp", [&m.lfoot_wrench, &m.rfoot_wrench], soles)?;
        }
        Ok(())
    }

    fn on_truth(&mut self, m: &sim_truth_t) -> anyhow::Result<()> {
        self.set_time(m.utime, Some((Stream::Truth, m.seq)));
        self.scalars(SERIES, "com/truth", &m.com_pos)?;
        self.scalars(SERIES, "base_z/truth", &m.base_pos[2..])?;
        self.scalars(SERIES, "torso_rpy/truth", &rpy(&m.base_quat))?;
        self.scalars(
            SERIES,
            "foot_force/truth",
            &[m.lfoot_wrench[5], m.rfoot_wrench[5]],
        )?;
        if !self.due(Stream::Truth, m.utime) {
            return Ok(());
        }
        if self.truth.is_none() {
            let urdf = self.opts.urdf.clone();
            self.truth = Some(RobotFrames::truth(
                &self.rec,
                &urdf,
                &self.model.joint_names,
            )?);
        }
        if let Some(t) = &self.truth {
            t.log(&self.rec, &m.base_pos, &m.base_quat, &m.q)?;
        }
        let soles = self.soles(&m.base_pos, &m.base_quat, &m.q);
        self.arrows("contacts/truth", [&m.lfoot_wrench, &m.rfoot_wrench], soles)?;
        point(&self.rec, "com/truth", &m.com_pos, [0, 200, 80])?;
        self.trail(3, "com/truth_trail", m.com_pos)?;
        self.support_polygon(&m.base_quat, [&m.lfoot_wrench, &m.rfoot_wrench], soles)?;
        let f = m.push_force;
        if f.iter().any(|v| *v != 0.0) {
            self.rec.log(
                format!("{WORLD}/push"),
                &rerun::Arrows3D::from_vectors([f.map(|v| (v * 0.01) as f32)])
                    .with_origins([m.com_pos.map(|v| v as f32)])
                    .with_colors([rerun::Color::from_rgb(255, 0, 0)]),
            )?;
        }
        Ok(())
    }

    /// Convex hull of the loaded soles' corners (soles taken flat, yawed with the base).
    fn support_polygon(
        &self,
        base_quat: &[f64; 4],
        wrenches: [&[f64; 6]; 2],
        soles: [[f64; 3]; 2],
    ) -> anyhow::Result<()> {
        let [w, x, y, z] = *base_quat;
        let yaw = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
            .euler_angles()
            .2;
        let (s, c) = yaw.sin_cos();
        let [hl, hw] = self.opts.foot_half_size;
        let mut corners = Vec::new();
        let mut height = 0.0;
        for (wr, p) in wrenches.iter().zip(soles) {
            if wr[5] > LOADED_N {
                height = p[2];
                for (dx, dy) in [(hl, hw), (hl, -hw), (-hl, hw), (-hl, -hw)] {
                    corners.push([p[0] + c * dx - s * dy, p[1] + s * dx + c * dy]);
                }
            }
        }
        let hull: Vec<[f32; 3]> = convex_hull(corners)
            .into_iter()
            .map(|[x, y]| [x as f32, y as f32, height as f32])
            .collect();
        self.rec.log(
            format!("{WORLD}/support_polygon"),
            &rerun::LineStrips3D::new([hull]),
        )?;
        Ok(())
    }

    fn on_plan(&mut self, m: &plan_t) -> anyhow::Result<()> {
        self.set_time(m.utime, None);
        let [hl, hw] = self.opts.foot_half_size;
        let centers: Vec<[f32; 3]> = m
            .footsteps
            .iter()
            .map(|f| f.pos.map(|v| v as f32))
            .collect();
        let quats: Vec<rerun::Quaternion> = m
            .footsteps
            .iter()
            .map(|f| {
                let [w, x, y, z] = f.quat.map(|v| v as f32);
                rerun::Quaternion::from_xyzw([x, y, z, w])
            })
            .collect();
        let n = centers.len();
        self.rec.log(
            format!("{WORLD}/plan/footsteps"),
            &rerun::Boxes3D::from_centers_and_half_sizes(
                centers,
                vec![[hl as f32, hw as f32, 0.005]; n],
            )
            .with_quaternions(quats),
        )?;
        let vrps: Vec<[f32; 3]> = m
            .segments
            .iter()
            .filter(|s| s.kind == lcmtypes::draco::dcm_segment_t::EXPONENTIAL)
            .map(|s| s.vrp.map(|v| v as f32))
            .collect();
        self.rec.log(
            format!("{WORLD}/plan/vrp"),
            &rerun::Points3D::new(vrps).with_radii([0.012]),
        )?;
        let mut dcm: Vec<[f32; 3]> = m
            .segments
            .iter()
            .map(|s| s.dcm_start.map(|v| v as f32))
            .collect();
        if let Some(s) = m.segments.last() {
            dcm.push(s.dcm_end.map(|v| v as f32));
        }
        self.rec.log(
            format!("{WORLD}/plan/dcm"),
            &rerun::LineStrips3D::new([dcm]),
        )?;
        self.text(
            "plan",
            format!(
                "plan {}: {} footsteps, {} DCM segments",
                m.plan_id, m.n_footsteps, m.n_segments
            ),
            TextLogLevel::INFO,
        )
    }

    fn on_bridge(&mut self, m: &bridge_status_t) -> anyhow::Result<()> {
        self.set_time(m.utime, None);
        self.scalars(
            SERIES,
            "bridge/counters",
            &[
                m.lockstep_timeouts as f64,
                m.commands_rejected as f64,
                m.watchdog_trips as f64,
            ],
        )?;
        if self.bridge != Some((m.mode, m.faults)) {
            self.bridge = Some((m.mode, m.faults));
            let mode = match m.mode {
                bridge_status_t::MODE_OFF => "off",
                bridge_status_t::MODE_DAMPING => "damping",
                bridge_status_t::MODE_RUNNING => "running",
                bridge_status_t::MODE_FAULT => "FAULT",
                _ => "unknown",
            };
            let level = if m.faults != 0 || m.mode == bridge_status_t::MODE_FAULT {
                TextLogLevel::WARN
            } else {
                TextLogLevel::INFO
            };
            let text = format!(
                "{} bridge: {mode}, faults {:#x} {}",
                m.bridge, m.faults, m.fault_text
            );
            self.text("bridge", text, level)?;
        }
        Ok(())
    }

    fn on_user(&mut self, m: &user_cmd_t) -> anyhow::Result<()> {
        self.set_time(m.utime, None);
        let text = format!(
            "user command {} (behavior {}): steps {} length {} turn {} strafe {} {}",
            m.cmd_id, m.behavior, m.n_steps, m.step_length, m.turn, m.strafe, m.note
        );
        self.text("user", text, TextLogLevel::INFO)
    }

    fn on_sim_ctrl(&mut self, m: &sim_ctrl_t) -> anyhow::Result<()> {
        self.set_time(m.utime, None);
        self.text("sim", format!("sim control: {m:?}"), TextLogLevel::DEBUG)
    }
}
