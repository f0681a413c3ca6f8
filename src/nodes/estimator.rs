//! `draco node estimator`: DRACO_SENSORS -> the configured estimator (kinematic or Kalman
//! filter, `robots/draco3/estimator.toml`) -> DRACO_STATE; the controller's stance choice
//! (DRACO_WBC `stance_request`) re-anchors the kinematic estimator when it changes, if the
//! configuration's `controller_stance` says so.

use super::{dropped, inbox, ordered_inbox, Inbox, Node, OrderedInbox};
use estimator::alignment::Alignment;
use estimator::{Estimator, EstimatorConfig, Kind, SensorSample};
use lcmtypes::channels;
use lcmtypes::draco::{sensors_t, state_t, wbc_t};

/// The estimator's view of one DRACO_SENSORS sample.
pub fn sample_of(s: &sensors_t) -> SensorSample<'_> {
    SensorSample {
        t: s.utime as f64 * 1e-6,
        q: &s.q,
        qd: &s.qd,
        imu_quat: s.imu_quat,
        imu_gyro: s.imu_gyro,
        imu_accel: s.imu_accel,
        foot_force_z: s.foot_force_z,
    }
}

/// The controller's stance choices (DRACO_WBC `stance_request`: -1 none, 0 left, 1 right),
/// passed on to an estimator when they change, if `enabled` (`controller_stance`).
#[derive(Clone, Copy, Debug)]
pub struct StanceRequests {
    /// Whether the requests re-anchor the estimator.
    pub enabled: bool,
    last: i8,
}

impl StanceRequests {
    /// No request seen yet.
    pub fn new(enabled: bool) -> Self {
        StanceRequests { enabled, last: -1 }
    }

    /// The stance to set for the request in `w`, if it is a new one.
    pub fn on_wbc(&mut self, w: &wbc_t) -> Option<estimator::Side> {
        let changed = w.stance_request != self.last;
        self.last = w.stance_request;
        match w.stance_request {
            0 if changed && self.enabled => Some(estimator::Side::Left),
            1 if changed && self.enabled => Some(estimator::Side::Right),
            _ => None,
        }
    }
}

/// The estimator node.
pub struct EstimatorNode {
    est: Estimator,
    sensors: Option<OrderedInbox<sensors_t>>,
    wbc: Option<Inbox<wbc_t>>,
    stance: StanceRequests,
    out: state_t,
    /// States published.
    published: u64,
    /// The IMU alignment's outcome last reported.
    alignment: Alignment,
}

impl EstimatorNode {
    /// With the DRACO 3 model and `robots/draco3/estimator.toml` (or `config`); `kind`
    /// overrides the file's choice of estimator.
    pub fn new(config: Option<&std::path::Path>, kind: Option<Kind>) -> anyhow::Result<Self> {
        let m = model::draco3(crate::robot::dir()?, model::BaseKind::Floating)?;
        let mut cfg = match config {
            Some(p) => EstimatorConfig::load(p),
            None => EstimatorConfig::draco3(crate::robot::dir()?),
        }
        .map_err(anyhow::Error::msg)?;
        if let Some(k) = kind {
            cfg.kind = k;
        }
        let stance = StanceRequests::new(cfg.controller_stance);
        Ok(EstimatorNode {
            est: Estimator::new(m, cfg)?,
            sensors: None,
            wbc: None,
            stance,
            out: state_t::default(),
            published: 0,
            alignment: Alignment::Pending,
        })
    }
}

impl EstimatorNode {
    /// Says on stderr, once, what the IMU alignment concluded (docs/draco3.md "IMU alignment").
    fn report_alignment(&mut self, utime: i64) {
        let now = self.est.alignment();
        if now == self.alignment {
            return;
        }
        self.alignment = now;
        let t = utime as f64 * 1e-6;
        match now {
            Alignment::Applied(d) => {
                let (roll, pitch, _) = d.euler_angles();
                eprintln!(
                    "estimator: t {t:.3} s: IMU aligned on the soles: mounting turned by \
                     roll {:.2} mrad, pitch {:.2} mrad",
                    roll * 1e3,
                    pitch * 1e3
                );
            }
            Alignment::TooTilted(tilt) => eprintln!(
                "estimator: t {t:.3} s: IMU alignment refused: the soles and the IMU differ by \
                 {:.1} mrad (not level ground, or a loose IMU); the mounting is left as built",
                tilt * 1e3
            ),
            Alignment::SolesDisagree(apart) => eprintln!(
                "estimator: t {t:.3} s: IMU alignment refused: the soles' normals differ by \
                 {:.1} mrad (uneven ground, or a mis-zeroed leg joint); the mounting is left \
                 as built",
                apart * 1e3
            ),
            Alignment::Pending => {}
        }
    }
}

impl Node for EstimatorNode {
    fn counters(&self) -> Vec<(&'static str, u64)> {
        vec![
            ("states published", self.published),
            ("samples dropped (out of order)", dropped(&self.sensors)),
        ]
    }

    fn attach(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        self.sensors = Some(ordered_inbox(lcm, channels::SENSORS, 64)?);
        self.wbc = Some(inbox(lcm, channels::WBC, 64)?);
        Ok(())
    }

    fn poll(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<bool> {
        // the controller's stance choice, taken when it changes
        let wbc = self.wbc.as_ref().expect("attached").clone();
        while let Some(w) = wbc.borrow_mut().pop_front() {
            if let Some(st) = self.stance.on_wbc(&w) {
                self.est.set_stance(st);
            }
        }
        let inbox = self.sensors.as_ref().expect("attached").queue();
        while let Some(s) = inbox.borrow_mut().pop_front() {
            self.est.update(&sample_of(&s));
            self.report_alignment(s.utime);
            let e = self.est.estimate();
            let o = &mut self.out;
            o.utime = s.utime;
            o.seq = s.seq;
            o.base_pos
                .copy_from_slice(&e.q[super::base_msg::Q_POSITION]);
            o.base_quat = super::base_msg::wire_quat(&e.q);
            o.base_lin_vel = e.base_lin_vel_world;
            o.base_ang_vel = e.base_ang_vel_world;
            o.com_pos = e.com;
            o.com_vel = e.com_vel;
            o.dcm = e.dcm;
            o.dcm_vel = e.dcm_vel;
            o.stance_foot = if e.stance == estimator::Side::Left {
                state_t::STANCE_LEFT
            } else {
                state_t::STANCE_RIGHT
            };
            o.contact = e.contact;
            // contact: load-bearing; contact_prob: 1 loaded, 0.5 touching by kinematics only
            o.contact_prob = [0, 1].map(|k| {
                if e.contact[k] {
                    1.0
                } else if e.touching[k] {
                    0.5
                } else {
                    0.0
                }
            });
            lcm.publish(channels::STATE, &self.out)?;
            self.published += 1;
        }
        Ok(true)
    }
}
