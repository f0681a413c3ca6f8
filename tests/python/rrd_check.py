"""Read .rrd files written by draco (viz node or `draco log to-rrd`) back with rerun-sdk 0.36.3
and report, as JSON on stdout, what a test needs to judge them:

* per file: the row count of every entity (static rows counted apart), the joint names on
  /joints/q, the largest |CoM z (estimator) - CoM z (simulator truth)| over matching ticks,
  and the mean sum of the measured foot normal forces from FROM_S seconds on;
* m*g of the URDF's robot from Pinocchio (the oracle for the force check) and its 27
  movable joint names.

usage: rrd_check.py URDF FROM_S FILE.rrd [FILE.rrd ...]
"""

import json
import sys
from collections import defaultdict

import numpy as np
import pinocchio as pin
import rerun as rr


def scalars(batch, name="Scalars:scalars"):
    col = batch.column(batch.schema.get_field_index(name))
    return [None if v is None else list(v) for v in col.to_pylist()]


def column(batch, name):
    i = batch.schema.get_field_index(name)
    return None if i < 0 else batch.column(i).to_pylist()


def read(path, from_s):
    rows, static_rows = defaultdict(int), defaultdict(int)
    series = defaultdict(dict)  # entity -> tick -> values
    times = {}  # tick -> sim_time [s]
    names = None
    wanted = {"/series/com/est", "/series/com/truth", "/series/foot_force/measured"}
    for chunk in rr.experimental.RrdReader(path).stream():
        ent = chunk.entity_path
        if chunk.is_static:
            static_rows[ent] += chunk.num_rows
            if ent == "/joints/q":
                b = chunk.to_record_batch()
                got = column(b, "SeriesLines:names")
                if got:
                    names = got[-1]
            continue
        rows[ent] += chunk.num_rows
        if ent in wanted:
            b = chunk.to_record_batch()
            ticks = column(b, "tick")
            st = column(b, "sim_time")
            for t, s, v in zip(ticks, st, scalars(b)):
                series[ent][t] = v
                times[t] = s
    com_err = None
    est, tru = series["/series/com/est"], series["/series/com/truth"]
    common = sorted(set(est) & set(tru))
    if common:
        com_err = max(abs(est[t][2] - tru[t][2]) for t in common)
    forces = [
        sum(v)
        for t, v in series["/series/foot_force/measured"].items()
        if times[t] is not None and _secs(times[t]) >= from_s
    ]
    return {
        "rows": dict(rows),
        "static_rows": dict(static_rows),
        "joint_names": names,
        "com_z_err_max_m": com_err,
        "com_samples": len(common),
        "foot_force_sum_mean_n": float(np.mean(forces)) if forces else None,
        "foot_force_samples": len(forces),
    }


def _secs(v):
    # sim_time comes back as a duration (numpy timedelta64 / datetime.timedelta) or ns
    if hasattr(v, "total_seconds"):
        return v.total_seconds()
    if isinstance(v, np.timedelta64):
        return v / np.timedelta64(1, "s")
    return float(v) * 1e-9


def main():
    urdf, from_s, files = sys.argv[1], float(sys.argv[2]), sys.argv[3:]
    model = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
    mass = sum(i.mass for i in model.inertias)
    out = {
        "mg_n": mass * 9.81,
        "urdf_joints": [n for n in model.names[2:]],
        "files": {f: read(f, from_s) for f in files},
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
