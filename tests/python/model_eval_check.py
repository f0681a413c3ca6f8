"""Checks the JSON of `draco model eval --json` (stdin) against Pinocchio 4.1.0.

argv: URDF, floating (0/1), then q and v as comma-separated lists in our convention. Prints the
largest relative error per key and exits 1 if any exceeds 1e-9.
"""
import json
import sys

import numpy as np
import pinocchio as pin

urdf, floating = sys.argv[1], sys.argv[2] == "1"
q_ours = np.array([float(x) for x in sys.argv[3].split(",")])
v_ours = np.array([float(x) for x in sys.argv[4].split(",")])
out = json.load(sys.stdin)
# Pinocchio drops inertia welded to the universe from centroidal terms, so the fixed-base
# reference is the floating model held at the identity with zero base velocity.
model = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
model.gravity.linear = np.array([0, 0, -9.81])
data = model.createData()
names = out["joint_names"]
iq = np.array(list(range(7)) + [model.joints[model.getJointId(n)].idx_q for n in names])
iv = np.array(list(range(6)) + [model.joints[model.getJointId(n)].idx_v for n in names])
q, v = np.zeros(model.nq), np.zeros(model.nv)
if floating:
    q[iq], v[iv] = q_ours, v_ours
    cols = iv
else:
    q[6] = 1.0
    q[iq[7:]], v[iv[6:]] = q_ours, v_ours
    cols = iv[6:]
errs = {}


def check(key, ours, ref):
    ours, ref = np.asarray(ours, float), np.asarray(ref, float)
    assert ours.shape == ref.shape, (key, ours.shape, ref.shape)
    e = float(np.max(np.abs(ours - ref))) / max(float(np.max(np.abs(ref))), 1.0)
    errs[key] = max(errs.get(key, 0.0), e)


M = pin.crba(model, data, q)
M = np.triu(M) + np.triu(M, 1).T
check("M", out["M"], M[np.ix_(cols, cols)])
check("nle", out["nle"], pin.nonLinearEffects(model, data, q, v)[cols])
check("g", out["g"], pin.computeGeneralizedGravity(model, data, q)[cols])
check("com", out["com"], pin.centerOfMass(model, data, q, v))
check("J_com", out["J_com"], pin.jacobianCenterOfMass(model, data, q)[:, cols])
check("A_G", out["A_G"], pin.ccrba(model, data, q, v)[:, cols])
pin.computeJointJacobians(model, data, q)
pin.updateFramePlacements(model, data)
for name, f in out["frames"].items():
    fid = model.getFrameId(name, pin.BODY)
    check("frames.translation", f["translation"], data.oMf[fid].translation)
    check("frames.rotation", f["rotation"], data.oMf[fid].rotation)
    check("frames.J", f["J"], pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:, cols])
print(json.dumps(errs))
sys.exit(0 if all(e <= 1e-9 for e in errs.values()) else 1)
