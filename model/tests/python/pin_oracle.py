"""Pinocchio 4.1.0 oracle for the `model` crate.

Reads from stdin a JSON header line, then for each state a block of little-endian f64 written by
model/tests/against_pinocchio.rs (inputs followed by our results), recomputes every quantity with
Pinocchio on the same URDF and prints one JSON line: the largest relative error per quantity
(|ours - pinocchio|_max / max(|pinocchio|_max, 1)) and the worst state.
"""
import json
import sys

import numpy as np
import pinocchio as pin

hdr = json.loads(sys.stdin.buffer.readline())
floating = hdr["floating"]
model = pin.buildModelFromUrdf(hdr["urdf"], pin.JointModelFreeFlyer()) if floating else pin.buildModelFromUrdf(hdr["urdf"])
model.gravity.linear = np.array([0, 0, -9.81])
data = model.createData()
# Pinocchio leaves inertia welded to the universe out of its centroidal algorithms, so a
# fixed-base model would drop the torso from the CoM. A fixed base is a floating base held at
# the identity with zero base velocity: the centroidal references for the fixed base come from
# the floating model at that state (joint columns only).
cmodel = model if floating else pin.buildModelFromUrdf(hdr["urdf"], pin.JointModelFreeFlyer())
cmodel.gravity.linear = np.array([0, 0, -9.81])
cdata = cmodel.createData()
nq, nv = model.nq, model.nv
assert (nq, nv) == (hdr["nq"], hdr["nv"]), (nq, nv, hdr)
off_q, off_v = (7, 6) if floating else (0, 0)
# our joint order -> Pinocchio's
pq = list(range(off_q))
pv = list(range(off_v))
for name in hdr["joint_names"]:
    j = model.joints[model.getJointId(name)]
    pq.append(j.idx_q)
    pv.append(j.idx_v)
pq, pv = np.array(pq), np.array(pv)
frames = [model.getFrameId(n, pin.BODY) for n in hdr["frames"]]
assert all(f < len(model.frames) for f in frames), "a frame is missing in Pinocchio"
nf = len(frames)


def to_pin_q(q):
    out = np.zeros(nq)
    out[pq] = q
    return out


def to_pin_v(v):
    out = np.zeros(nv)
    out[pv] = v
    return out


def from_pin_v(x):  # vectors / matrix columns indexed by v
    return x[..., pv]


if floating:
    cq, cv, to_c_q, to_c_v, from_c_v = pq, pv, to_pin_q, to_pin_v, from_pin_v
else:
    cq = np.array(list(range(7)) + [cmodel.joints[cmodel.getJointId(n)].idx_q for n in hdr["joint_names"]])
    cv = np.array(list(range(6)) + [cmodel.joints[cmodel.getJointId(n)].idx_v for n in hdr["joint_names"]])

    def to_c_q(q_ours):
        out = np.zeros(cmodel.nq)
        out[6] = 1.0
        out[cq[7:]] = q_ours
        return out

    def to_c_v(v_ours):
        out = np.zeros(cmodel.nv)
        out[cv[6:]] = v_ours
        return out

    def from_c_v(x):
        return x[..., cv[6:]]


layout = [("q", nq), ("v", nv), ("a", nv), ("q1", nq), ("dt", 1),
          ("M", nv * nv), ("nle", nv), ("g", nv), ("tau", nv), ("com", 3), ("vcom", 3),
          ("J_com", 3 * nv), ("A_G", 6 * nv), ("h_G", 6), ("dA_G_v", 6), ("I_G_mass", 1), ("I_G", 9),
          ("integrate", nq), ("difference", nv)]
per_frame = [("translation", 3), ("rotation", 9), ("J_world", 6 * nv), ("J_local", 6 * nv), ("J_lwa", 6 * nv),
             ("v_local", 6), ("dJv_local", 6), ("dJv_lwa", 6), ("dJv_world", 6)]
block = sum(n for _, n in layout) + nf * sum(n for _, n in per_frame)

worst = {}


def check(name, ours, ref, state):
    ours, ref = np.asarray(ours, float).ravel(), np.asarray(ref, float).ravel()
    err = float(np.max(np.abs(ours - ref))) / max(float(np.max(np.abs(ref))), 1.0)
    if name not in worst or err > worst[name][0]:
        worst[name] = (err, state)


count = 0
while True:
    raw = sys.stdin.buffer.read(block * 8)
    if not raw:
        break
    assert len(raw) == block * 8, "truncated block"
    x = np.frombuffer(raw, dtype="<f8")
    vals, i = {}, 0
    for name, n in layout:
        vals[name] = x[i:i + n]
        i += n
    q, v, a, q1, dt = to_pin_q(vals["q"]), to_pin_v(vals["v"]), to_pin_v(vals["a"]), to_pin_q(vals["q1"]), vals["dt"][0]
    s = count
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    check("M", vals["M"].reshape(nv, nv), M[np.ix_(pv, pv)], s)
    check("nle", vals["nle"], from_pin_v(pin.nonLinearEffects(model, data, q, v)), s)
    check("g", vals["g"], from_pin_v(pin.computeGeneralizedGravity(model, data, q)), s)
    check("rnea", vals["tau"], from_pin_v(pin.rnea(model, data, q, v, a)), s)
    cqq, cvv = to_c_q(vals["q"]), to_c_v(vals["v"])
    check("com", vals["com"], pin.centerOfMass(cmodel, cdata, cqq, cvv), s)
    check("vcom", vals["vcom"], cdata.vcom[0], s)
    check("J_com", vals["J_com"].reshape(3, nv), from_c_v(pin.jacobianCenterOfMass(cmodel, cdata, cqq)), s)
    Ag = pin.ccrba(cmodel, cdata, cqq, cvv)
    check("A_G", vals["A_G"].reshape(6, nv), from_c_v(Ag), s)
    check("h_G", vals["h_G"], cdata.hg.vector, s)
    check("I_G", np.r_[vals["I_G_mass"], vals["I_G"]], np.r_[cdata.Ig.mass, cdata.Ig.inertia.ravel()], s)
    dhg = pin.computeCentroidalMomentumTimeVariation(cmodel, cdata, cqq, cvv, np.zeros(cmodel.nv))
    check("dA_G_v", vals["dA_G_v"], dhg.vector, s)
    qi = pin.integrate(model, q, v * dt)
    ours_qi = to_pin_q(vals["integrate"])
    if floating and np.dot(ours_qi[3:7], qi[3:7]) < 0:
        qi[3:7] *= -1
    check("integrate", ours_qi, qi, s)
    check("difference", vals["difference"], from_pin_v(pin.difference(model, q, q1)), s)
    pin.forwardKinematics(model, data, q, v, np.zeros(nv))
    pin.updateFramePlacements(model, data)
    pin.computeJointJacobians(model, data, q)
    for fi, fid in enumerate(frames):
        fv = {}
        for name, n in per_frame:
            fv[name] = x[i:i + n]
            i += n
        oMf = data.oMf[fid]
        check("frame translation", fv["translation"], oMf.translation, s)
        check("frame rotation", fv["rotation"].reshape(3, 3), oMf.rotation, s)
        for key, rf in (("J_world", pin.WORLD), ("J_local", pin.LOCAL), ("J_lwa", pin.LOCAL_WORLD_ALIGNED)):
            J = pin.getFrameJacobian(model, data, fid, rf)
            check("frame " + key, fv[key].reshape(6, nv), from_pin_v(J), s)
        check("frame v_local", fv["v_local"], pin.getFrameVelocity(model, data, fid, pin.LOCAL).vector, s)
        for key, rf in (("dJv_local", pin.LOCAL), ("dJv_lwa", pin.LOCAL_WORLD_ALIGNED), ("dJv_world", pin.WORLD)):
            acc = pin.getFrameClassicalAcceleration(model, data, fid, rf).vector
            check("frame " + key, fv[key], acc, s)
    count += 1

print(json.dumps({"states": count, "frames": nf, "worst": {k: {"rel_err": e, "state": st} for k, (e, st) in worst.items()}}))
