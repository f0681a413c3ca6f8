//! The ethercrab master against the software DRACO 3 bus, in process behind `PduTx`/`PduRx`:
//! bring-up to OP, 10,000 cycles with no working-counter error, every mapped field round-trips
//! through the process-data image, parameters arrive by SDO, an unplugged board is detected.

use hw_bridge::io::{ActuatorOutputs, BusIo};
use hw_bridge::master::{Link, Master};
use hw_bridge::transport::SharedRing;
use hw_bridge::{ActuatorCommand, Board, BusConfig};
use std::sync::{Arc, Mutex};

fn setup() -> (BusConfig, BusIo, SharedRing) {
    let bus = BusConfig::load(robot_dir().ethercat_toml()).unwrap();
    let model = model::draco3(&robot_dir(), model::BaseKind::Floating).unwrap();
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

#[test]
fn parameters_arrive_by_sdo_in_preop() {
    let (bus, io, ring) = setup();
    let params = bus.load_params().unwrap();
    let m = Master::bring_up(
        Link::InProcess(ring.clone(), hw_bridge::softbus::loopback(io)),
        &bus.names(),
        &params,
    )
    .unwrap();
    let r = ring.lock().unwrap();
    let mut n = 0;
    for (d, p) in r.devices.iter().zip(&params) {
        for (index, v) in p
            .as_ref()
            .expect("every board has a .params file")
            .entries()
        {
            assert_eq!(
                d.od.value(index, 0),
                Some(v.as_f64()),
                "{}",
                d.identity().name
            );
            n += 1;
        }
    }
    // 25 actuators × 7 keys, and the cycle period of the Medulla and the Sensillum
    assert_eq!(n, 25 * 7 + 2, "parameters downloaded");
    drop(r);
    // read back through the master: the left knee's effort limit, and an identity object
    let knee = bus.names().iter().position(|s| s == "L_Knee_FE").unwrap();
    let bits = m.sdo_read_u32(knee, 0x2013, 0).unwrap();
    assert_eq!(f32::from_bits(bits), 81.7);
    assert_eq!(m.sdo_read_u32(knee, 0x1018, 1).unwrap(), bus.vendor_id);
}

#[test]
fn a_bus_unlike_its_description_is_refused_with_the_reason() {
    let (bus, io, ring) = setup();
    let mut names = bus.names();
    names.swap(0, 1);
    let e = Master::bring_up(
        Link::InProcess(ring, hw_bridge::softbus::loopback(io.clone())),
        &names,
        &[],
    )
    .err()
    .expect("a swapped ring order must be refused");
    assert!(e.to_string().contains("L_Hip_AA"), "{e}");

    // a board whose outputs mapping the master reads short: SAFE-OP refused (AL 0x001D)
    let ring = Arc::new(Mutex::new(hw_bridge::softbus::ring(&bus, &io)));
    ring.lock().unwrap().devices[3].od.set(0x1600, 0, 2.0);
    let e = Master::bring_up(
        Link::InProcess(ring.clone(), hw_bridge::softbus::loopback(io)),
        &bus.names(),
        &[],
    )
    .err()
    .expect("a mis-sized SyncManager must keep the board out of SAFE-OP");
    assert!(e.to_string().contains("OP"), "{e}");
    let r = ring.lock().unwrap();
    assert_eq!(r.devices[3].state(), hw_bridge::esc::al::PREOP);
    assert_eq!(
        r.devices[3].al_status_code(),
        hw_bridge::esc::al_code::OUTPUT_CONFIG
    );
    assert_eq!(r.devices[4].state(), hw_bridge::esc::al::SAFEOP);
}

#[test]
fn distributed_clocks_align_every_board_to_the_reference() {
    let (bus, io, ring) = setup();
    let spread = |r: &hw_bridge::ring::Ring| {
        let t = r.system_times_ns();
        t.iter().max().unwrap() - t.iter().min().unwrap()
    };
    assert!(
        spread(&ring.lock().unwrap()) > 1_000_000_000,
        "clocks start seconds apart"
    );
    let mut m = Master::bring_up_with(
        Link::InProcess(ring.clone(), hw_bridge::softbus::loopback(io)),
        &bus.names(),
        &bus.load_params().unwrap(),
        hw_bridge::master::BringUpOptions {
            dc_sync0: Some(std::time::Duration::from_millis(1)),
            ..Default::default()
        },
    )
    .unwrap();
    let mut times = Vec::new();
    for _ in 0..500 {
        let r = m.cycle().unwrap();
        assert!(r.healthy(27), "{r:?}");
        times.push(r.dc.expect("DC cycle").0);
        std::thread::sleep(std::time::Duration::from_micros(500));
    }
    let s = spread(&ring.lock().unwrap());
    // what is left is the modelled propagation delay (≤ 2 × 150 ns per hop, 26 hops)
    assert!(s < 20_000, "system times differ by {s} ns after alignment");
    assert!(
        times.windows(2).all(|w| w[1] > w[0]),
        "reference time must advance"
    );
    // SYNC0 programmed on every board: cycle time 1 ms (0x09A0), SYNC0 + cyclic on (0x0981)
    for d in &ring.lock().unwrap().devices {
        assert_eq!(d.peek(0x09A0, 4), 1_000_000u32.to_le_bytes());
        assert_eq!(d.peek(0x0981, 1)[0] & 0x03, 0x03);
    }
}

/// The source tree's robot directory.
fn robot_dir() -> model::RobotDir {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots");
    model::RobotDir::new(root, model::RobotDirSource::SourceTree).unwrap()
}
