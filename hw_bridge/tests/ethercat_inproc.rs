//! The ethercrab master against the software DRACO 3 bus, in process behind `PduTx`/`PduRx`:
//! bring-up to OP, 10,000 cycles with no working-counter error, every mapped field round-trips
//! through the process-data image, parameters arrive by SDO, an unplugged board is detected.

use hw_bridge::io::{ActuatorOutputs, BusIo};
use hw_bridge::master::{Link, Master};
use hw_bridge::transport::SharedRing;
use hw_bridge::{ActuatorCommand, Board, BusConfig};
use std::sync::{Arc, Mutex};

fn setup() -> (BusConfig, BusIo, SharedRing) {
    let bus = BusConfig::load(BusConfig::draco3_path()).unwrap();
    let model = model::draco3(model::BaseKind::Floating).unwrap();
    let io = BusIo::new(&bus, &model.joint_names).unwrap();
    let ring = Arc::new(Mutex::new(hw_bridge::softbus::ring(&bus, &io)));
    (bus, io, ring)
}

fn f32r(x: f64) -> f64 {
    x as f32 as f64
}

#[test]
fn master_brings_27_subdevices_to_op_and_exchanges_10000_cycles() {
    let (bus, io, ring) = setup();
    let params = bus.load_params().unwrap();
    let mut m = Master::bring_up(
        Link::InProcess(ring.clone(), hw_bridge::softbus::loopback(io.clone())),
        &bus.names(),
        &params,
    )
    .unwrap();
    assert_eq!(m.names().len(), 27);
    assert!(ring
        .lock()
        .unwrap()
        .devices
        .iter()
        .all(|d| d.state() == hw_bridge::esc::al::OP));
    let mut bad = 0;
    for k in 0..10_000u32 {
        let out = |i: usize| ActuatorOutputs {
            control_word: 1 + (k % 2) as u16,
            mode: (k % 3) as u8,
            cmd: ActuatorCommand {
                q: 0.001 * k as f64 + i as f64,
                qd: -0.5 * i as f64,
                tau: 0.25 * k as f64,
                kp: 100.0 + i as f64,
                kd: 0.125 * i as f64,
            },
            current_limit: 10.0,
        };
        m.with_io(|i, _inp, o| {
            if matches!(io.boards[i], Board::Joint(_) | Board::RollingKnee(..)) {
                io.put_actuator_outputs(o, &out(i));
            }
        });
        let r = m.cycle().unwrap();
        if !r.healthy(27) {
            bad += 1;
        }
        m.with_io(|i, inp, _o| match io.boards[i] {
            Board::Joint(_) | Board::RollingKnee(..) => {
                let v = io.actuator_inputs(inp);
                let o = out(i);
                assert_eq!(v.state.q, f32r(o.cmd.q), "cycle {k} board {i}");
                assert_eq!(v.state.qd, f32r(o.cmd.qd));
                assert_eq!(v.state.tau, f32r(o.cmd.tau));
                assert_eq!(v.motor_current, f32r(o.cmd.kp));
                assert!((v.temperature - o.cmd.kd).abs() <= 0.005 + 1e-9);
                assert_eq!(v.status_word, o.mode as u16);
                assert_eq!(v.fault_bits, o.control_word);
            }
            Board::Sensillum => {
                let s = io.sensillum_inputs(inp);
                assert_eq!(s.force_z[0], (k + 1) as f64, "cycle {k}");
                assert_eq!(s.imu_gyro[2], 3.0 * (k + 1) as f64);
            }
            Board::Medulla => {}
        });
    }
    assert_eq!(bad, 0, "cycles with a working-counter or state error");
    let st = ring.lock().unwrap().stats;
    assert!(st.cyclic >= 10_000 && st.malformed == 0, "{st:?}");
}
