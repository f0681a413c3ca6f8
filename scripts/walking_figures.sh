#!/bin/bash
# The walking and estimation figures of issues 6 and 7: summaries of each scenario, est-eval of
# two recorded runs, the step-length sweep, the constant push. Needs a release build:
# cargo build --release.
cd "$(dirname "$0")/.."
D=${CARGO_TARGET_DIR:-target}/release/draco
keys="fell walk_finished touchdowns dcm_err_max_m torso_roll_max_rad torso_pitch_max_rad footstep_err_max_m distance_m speed_mps step_length_m turn_rad strafe_m knee_gap_max_rad push_max_held_n com_drift_m rtf"
show() { python3 -c "import json,sys; d=json.loads(sys.stdin.read().strip().splitlines()[-1]); print('$1', {k: (round(d[k],4) if isinstance(d[k], float) else d[k]) for k in '$keys'.split() if k in d})"; }
ee() { $D est-eval $1 --json | python3 -c "import json,sys; d=json.load(sys.stdin); print('$1', round(d['distance_m'],2), [(k, {x: round(d[k][x],4) for x in ['vel_rmse_mps','pos_drift_m','drift_pct_of_distance','ori_err_max_rad','contact_events','contact_missed','contact_timing_err_max_s']}) for k in ['kinematic','kf']])"; }
$D sim --scenario step_in_place --in-process --json --log target/figures-step_in_place.lcmlog 2>/dev/null | show step_in_place
$D sim --scenario walk_forward --in-process --json --log target/figures-walk_forward.lcmlog 2>/dev/null | show walk_forward
$D sim --scenario turn --in-process --json 2>/dev/null | show turn
$D sim --scenario strafe --in-process --json 2>/dev/null | show strafe
$D sim --scenario step_in_place --in-process --json --estimator kf 2>/dev/null | show step_in_place_kf
$D sim --scenario walk_forward --in-process --json --estimator kf 2>/dev/null | show walk_forward_kf
$D sim --scenario walk --steps 12 --step-length 0.2 --stop-after 4 --in-process --json 2>/dev/null | show walk_stop
ee target/figures-step_in_place.lcmlog
ee target/figures-walk_forward.lcmlog
for L in 0.3 0.32 0.35; do $D sim --scenario walk --steps 12 --step-length $L --in-process --json 2>/dev/null | show walk_$L; done
$D sim --scenario push_const --in-process --json 2>/dev/null | show push_const
$D sim --scenario push_const --in-process --json --no-noise 2>/dev/null | show push_const_nonoise
$D sim --scenario balance --in-process --json 2>/dev/null | show balance
