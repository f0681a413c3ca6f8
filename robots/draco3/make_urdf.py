#!/usr/bin/env python3
"""Writes robots/draco3/draco3.urdf, the project's own model of the DRACO 3 humanoid.

Numbers: joint placements, axes and limits, link masses, CoMs and inertia tensors are those of
the lab's controller model (PnC HEAD `draco_rel_path.urdf`), transcribed from
docs/draco3.md "Model" and the saved data. Two deliberate choices:

* the torso CoM is the measured one (-0.031658, -0.00003865, 0.12519) with mass 7.856 kg, not
  the lateral offset the lab tuned on hardware to cancel a bias (docs/draco3.md);
* geometry is our own: primitive visuals for every link, a primitive collision shape for every
  link with mass (a link without one falls through the ground), and each sole a box whose
  bottom face is exactly the `*_foot_contact` frame (0.22 m x 0.10 m, docs/draco3.md).

Run `python3 robots/draco3/make_urdf.py` after editing a table; the output is committed.
"""
import math
import pathlib

PI6 = 0.523599

# (name, parent link, child link, xyz, rpy, axis, lower, upper, effort, velocity) in URDF order.
REVOLUTE = [
    ("neck_pitch", "torso_link", "neck_pitch_link", (-0.0025, 0, 0.352), (0, 0, 0), "0 1 0", -0.523599, 1.309, 8.8, 76),
    ("l_shoulder_fe", "torso_link", "l_shoulder_fe_link", (-0.05, 0.156, 0.2625), (PI6, 0, 0), "0 1 0", -2.26893, 0.698132, 18, 47),
    ("l_shoulder_aa", "l_shoulder_fe_link", "l_shoulder_aa_link", (0, 0, 0), (-PI6, 0, 0), "1 0 0", 0, 2.0944, 18, 47),
    ("l_shoulder_ie", "l_shoulder_aa_link", "l_shoulder_ie_link", (0, 0, 0), (0, 0, 0), "0 0 1", -1.55, 1.55, 18, 47),
    ("l_elbow_fe", "l_shoulder_ie_link", "l_elbow_fe_link", (0, 0, -0.25), (0, 0, 0), "0 1 0", -2.094, 0.0872665, 10, 59.2),
    ("l_wrist_ps", "l_elbow_fe_link", "l_wrist_ps_link", (0, 0, 0), (0, 0, 0), "0 0 1", -1.571, 1.571, 12, 71),
    ("l_wrist_pitch", "l_wrist_ps_link", "l_wrist_pitch_link", (0, 0, -0.1578), (0, 0, 0), "0 1 0", -1.571, 1.571, 8.8, 76),
    ("r_shoulder_fe", "torso_link", "r_shoulder_fe_link", (-0.05, -0.156, 0.2625), (-PI6, 0, 0), "0 1 0", -2.26893, 0.698132, 18, 47),
    ("r_shoulder_aa", "r_shoulder_fe_link", "r_shoulder_aa_link", (0, 0, 0), (PI6, 0, 0), "1 0 0", -2.0944, 0, 18, 47),
    ("r_shoulder_ie", "r_shoulder_aa_link", "r_shoulder_ie_link", (0, 0, 0), (0, 0, 0), "0 0 1", -1.5, 1.5, 18, 47),
    ("r_elbow_fe", "r_shoulder_ie_link", "r_elbow_fe_link", (0, 0, -0.25), (0, 0, 0), "0 1 0", -2.094, 0.0872665, 10, 59.2),
    ("r_wrist_ps", "r_elbow_fe_link", "r_wrist_ps_link", (0, 0, 0), (0, 0, 0), "0 0 1", -1.571, 1.571, 12, 71),
    ("r_wrist_pitch", "r_wrist_ps_link", "r_wrist_pitch_link", (0, 0, -0.1578), (0, 0, 0), "0 1 0", -1.571, 1.571, 8.8, 76),
    ("l_hip_ie", "torso_link", "l_hip_ie_link", (0, 0.06, -0.0893782), (PI6, 0, 0), "0 0 1", -0.872665, 0.872665, 44, 8.1),
    ("l_hip_aa", "l_hip_ie_link", "l_hip_aa_link", (0, 0, -0.07), (-PI6, 0, 0), "1 0 0", -0.261799, 0.785398, 56, 5.1),
    ("l_hip_fe", "l_hip_aa_link", "l_hip_fe_link", (0, 0, 0), (0, 0, 0), "0 1 0", -1.52716, 0.523599, 59.6, 36.7),
    ("l_knee_fe_jp", "l_hip_fe_link", "l_knee_fe_lp", (0, 0, -0.324231), (0, 0, 0), "0 1 0", -0.0872665, 1.52716, 40.85, 13.35),
    ("l_knee_fe_jd", "l_knee_fe_lp", "l_knee_fe_ld", (0, 0, -0.1117386), (0, 0, 0), "0 1 0", -0.0872665, 1.52716, 40.85, 13.35),
    ("l_ankle_fe", "l_knee_fe_ld", "l_ankle_fe_link", (0, 0.00599, -0.248231), (0, 0, 0), "0 1 0", -1.5708, 1.0472, 44, 8.1),
    ("l_ankle_ie", "l_ankle_fe_link", "l_ankle_ie_link", (0, 0, 0), (0, 0, 0), "1 0 0", -0.785398, 0.261799, 30, 11.1),
    ("r_hip_ie", "torso_link", "r_hip_ie_link", (0, -0.06, -0.0893782), (-PI6, 0, 0), "0 0 1", -0.872665, 0.872665, 44, 8.1),
    ("r_hip_aa", "r_hip_ie_link", "r_hip_aa_link", (0, 0, -0.07), (PI6, 0, 0), "1 0 0", -0.785398, 0.261799, 56, 5.1),
    ("r_hip_fe", "r_hip_aa_link", "r_hip_fe_link", (0, 0, 0), (0, 0, 0), "0 1 0", -1.52716, 0.523599, 59.6, 36.7),
    ("r_knee_fe_jp", "r_hip_fe_link", "r_knee_fe_lp", (0, 0, -0.324231), (0, 0, 0), "0 1 0", -0.0872665, 1.52716, 40.85, 13.35),
    ("r_knee_fe_jd", "r_knee_fe_lp", "r_knee_fe_ld", (0, 0, -0.1117386), (0, 0, 0), "0 1 0", -0.0872665, 1.52716, 40.85, 13.35),
    ("r_ankle_fe", "r_knee_fe_ld", "r_ankle_fe_link", (0, -0.006, -0.248231), (0, 0, 0), "0 1 0", -1.5708, 1.0472, 44, 8.1),
    ("r_ankle_ie", "r_ankle_fe_link", "r_ankle_ie_link", (0, 0, 0), (0, 0, 0), "1 0 0", -0.261799, 0.785398, 30, 11.1),
]

# Fixed frames: (joint name, parent link, frame link, xyz, rpy).
FIXED = [
    ("torso_com", "torso_link", "torso_com_link", (-0.031658, -0.00003865, 0.12519), (0, 0, 0)),
    ("torso_imu_frame", "torso_link", "torso_imu", (0, 0, -0.09), (3.14159, 0, 3.14159)),
    ("camera_frame", "neck_pitch_link", "camera", (0.08, 0, 0.08), (0, 0, 0)),
    ("l_wrist_mount", "l_wrist_pitch_link", "l_sake_gripper_link", (0, 0, 0), (0, 0, 0)),
    ("l_camera_frame", "l_sake_gripper_link", "l_camera", (-0.05535, 0, -0.073), (0, 3.14, 0)),
    ("l_hand_contact_frame", "l_sake_gripper_link", "l_hand_contact", (0, 0, -0.150052), (0, 0, 0)),
    ("r_wrist_mount", "r_wrist_pitch_link", "r_sake_gripper_link", (0, 0, 0), (0, 0, 0)),
    ("r_camera_frame", "r_sake_gripper_link", "r_camera", (-0.05535, 0, -0.073), (0, 3.14, 0)),
    ("r_hand_contact_frame", "r_sake_gripper_link", "r_hand_contact", (0, 0, -0.150052), (0, 0, 0)),
    ("l_knee_adj", "l_knee_fe_lp", "l_knee_adj_link", (0, 0, -0.0557693), (0, 0, 0)),
    ("l_foot_contact_frame", "l_ankle_ie_link", "l_foot_contact", (0, 0, -0.076), (0, 0, 0)),
    ("r_knee_adj", "r_knee_fe_lp", "r_knee_adj_link", (0, 0, -0.0557693), (0, 0, 0)),
    ("r_foot_contact_frame", "r_ankle_ie_link", "r_foot_contact", (0, 0, -0.076), (0, 0, 0)),
]

# Inertial data: link -> (mass kg, CoM xyz m, (ixx, ixy, ixz, iyy, iyz, izz) kg m^2 about the CoM).
E6 = 1e-6
INERTIAL = {
    "torso_link": (7.856, (-0.031658, -0.00003865, 0.12519), (178517.35 * E6, -18.968 * E6, 28376.527 * E6, 181767.801 * E6, -50.398 * E6, 37147.31 * E6)),
    "neck_pitch_link": (1.394979, (0.0133603, -0.00105814, 0.050), (0.0026526, -2.37226e-05, -0.000179286, 0.00218170, -10.85488e-05, 0.00312442)),
    "l_shoulder_fe_link": (1.02127, (-0.0825089, -0.0272215, 0), (0.003, 0.000188, -1.077e-04, 0.002, -4.214e-07, 0.002)),
    "l_shoulder_aa_link": (0.880498, (0.0189446, 0.000135529, 0.00688183), (0.00104194, 5.17675e-06, -0.000110264, 0.00190054, 6.87354e-06, 0.00224159)),
    "l_shoulder_ie_link": (1.21235, (-0.00404627, 0.029987, -0.137257), (0.00490878, 4.35994e-05, -6.63613e-05, 0.00459797, 3.61794e-05, 0.00207282)),
    "l_elbow_fe_link": (0.990031, (-0.0190443, 0, -0.0633779), (0.00220347, -2.91162e-08, -0.000310918, 0.00297439, 2.27665e-07, 0.0021045)),
    "l_wrist_ps_link": (0.64434, (0.000229308, 0.0158433, -0.154), (0.001, 1.05504e-05, -5.41208e-06, 0.001, 4.65277e-05, 0.001)),
    "l_sake_gripper_link": (0.498, (5.4498e-05, 0.000382544, -0.061), (0.00091, 2.81199e-09, 2.07385e-07, 0.0004228, -5.81044e-06, 0.00091)),
    "r_shoulder_fe_link": (1.02127, (-0.0825089, 0.0272215, 6.40505e-05), (0.003, -0.000198378, 3.31293e-05, 0.002, -3.00004e-06, 0.002)),
    "r_shoulder_aa_link": (0.880498, (0.0189446, 0.000135529, 0.00688183), (0.00104194, 5.17675e-06, -0.000110264, 0.00190054, 6.87354e-06, 0.00224159)),
    "r_shoulder_ie_link": (1.21235, (-0.00404627, -0.029987, -0.137257), (0.00490973, -4.37742e-05, -6.62765e-05, 0.00459809, -3.39569e-05, 0.002074)),
    "r_elbow_fe_link": (0.990031, (-0.0190415, 1.75896e-05, -0.0633849), (0.00220407, -2.9063e-08, -0.000310786, 0.00297478, 2.27528e-07, 0.00210481)),
    "r_wrist_ps_link": (0.64434, (0.000229308, 0.0158433, -0.154481), (0.001, 5.23851e-06, -4.22277e-06, 0.001, 3.40912e-05, 0.001)),
    "r_sake_gripper_link": (0.498, (5.4498e-05, 0.000382544, -0.061), (0.00091, 2.81199e-09, 2.07385e-07, 0.0004228, -5.81044e-06, 0.00091)),
    "l_hip_ie_link": (0.162, (-0.00363703, 0.00531284, -0.0260463), (136.77063 * E6, -12.07781 * E6, 18.69536 * E6, 229.3943 * E6, 26.13639 * E6, 196.36211 * E6)),
    "l_hip_aa_link": (0.912, (-0.000880455, 0.00182239, -0.00110234), (870.08327 * E6, 36.28214 * E6, 12.89916 * E6, 865.69602 * E6, 26.99886 * E6, 1023.81075 * E6)),
    "l_hip_fe_link": (5.0, (0.00193727, -0.00408989, -0.1636), (61021.51 * E6, -47.486 * E6, 578.602 * E6, 67907.577 * E6, 3610.535 * E6, 14521.809 * E6)),
    "l_knee_fe_lp": (0.211, (-7.68312e-09, 0.0147631, -0.0260394), (778.97283 * E6, 0.00028 * E6, 0.00028 * E6, 447.80329 * E6, 3.84258 * E6, 484.80585 * E6)),
    "l_knee_adj_link": (0.156, (0.00907506, -0.006495, -0.017049), (461.2405 * E6, 20.74097 * E6, -22.60628 * E6, 252.3969 * E6, 36.06734 * E6, 342.40347 * E6)),
    "l_knee_fe_ld": (2.5, (0.00588785, 0.0041898, -0.0805522), (9986.75806 * E6, -264.73832 * E6, 40.35627 * E6, 11291.38892 * E6, 725.40626 * E6, 4054.98067 * E6)),
    "l_ankle_fe_link": (0.172, (-0.000143954, 0.0286126, -0.000732972), (83.52192 * E6, -0.09751 * E6, 2.33379 * E6, 54.43219 * E6, 0.68506 * E6, 95.29953 * E6)),
    "l_ankle_ie_link": (0.478, (-0.00321864, -0.00678326, -0.0440152), (1064.65492 * E6, -25.85803 * E6, 148.2107 * E6, 1820.44891 * E6, 145.81372 * E6, 1268.38379 * E6)),
    "r_hip_ie_link": (0.162, (-0.00363703, -0.00531284, -0.0260652), (136.77063 * E6, 12.07781 * E6, 18.69536 * E6, 229.3943 * E6, -26.13639 * E6, 196.36211 * E6)),
    "r_hip_aa_link": (0.912, (-0.000880446, -0.00180849, -0.00110234), (870.08327 * E6, -36.28214 * E6, 12.89916 * E6, 865.69602 * E6, -26.99886 * E6, 1023.81075 * E6)),
    "r_hip_fe_link": (5.0, (0.00193727, 0.00408989, -0.1636), (61021.51 * E6, 47.486 * E6, 578.602 * E6, 67907.577 * E6, -3610.535 * E6, 14521.809 * E6)),
    "r_knee_fe_lp": (0.211, (4.68497e-09, -0.0147631, -0.0260394), (778.97283 * E6, 0.00028 * E6, -0.00028 * E6, 447.80329 * E6, -3.84258 * E6, 484.80585 * E6)),
    "r_knee_adj_link": (0.156, (0.00907522, 0.00649535, -0.0170486), (461.2405 * E6, -20.74097 * E6, -22.60628 * E6, 252.3969 * E6, -36.06734 * E6, 342.40347 * E6)),
    "r_knee_fe_ld": (2.5, (0.00590237, -0.00420298, -0.0805676), (9986.75806 * E6, 264.73832 * E6, 40.35627 * E6, 11291.38892 * E6, -725.40626 * E6, 4054.98067 * E6)),
    "r_ankle_fe_link": (0.172, (-0.00026965, -0.0286127, -0.000732675), (83.52192 * E6, 0.09751 * E6, 2.33379 * E6, 54.43219 * E6, -0.68506 * E6, 95.29953 * E6)),
    "r_ankle_ie_link": (0.478, (-0.00321562, 0.00678152, -0.0440164), (1064.65492 * E6, 25.85803 * E6, 148.2107 * E6, 1820.44891 * E6, -145.81372 * E6, 1268.38379 * E6)),
}
FRAME_MASS = 1e-9  # massless frames: a tiny positive mass and inertia keep Bullet's importer happy
FRAME_INERTIA = 1e-12

SOLE = (0.22, 0.10, 0.04)  # sole box: length, width, thickness (m)

# Primitive geometry per link: list of (kind, dims, xyz, rpy, material). Used for visual and
# collision alike. Cylinders are along their local z; rpy turns them.
Y_CYL = (math.pi / 2, 0, 0)
X_CYL = (0, math.pi / 2, 0)


def arm(side):
    s = 1 if side == "l" else -1
    return {
        f"{side}_shoulder_fe_link": [("cylinder", (0.045, 0.09), (-0.03, s * 0.0, 0), Y_CYL, "dark")],
        f"{side}_shoulder_aa_link": [("sphere", (0.045,), (0, 0, 0), (0, 0, 0), "orange")],
        f"{side}_shoulder_ie_link": [("cylinder", (0.04, 0.20), (0, 0, -0.12), (0, 0, 0), "silver")],
        f"{side}_elbow_fe_link": [("sphere", (0.04,), (0, 0, 0), (0, 0, 0), "orange")],
        f"{side}_wrist_ps_link": [("cylinder", (0.035, 0.13), (0, 0, -0.08), (0, 0, 0), "silver")],
        f"{side}_wrist_pitch_link": [("sphere", (0.03,), (0, 0, 0), (0, 0, 0), "orange")],
        f"{side}_sake_gripper_link": [("box", (0.05, 0.08, 0.11), (0, 0, -0.085), (0, 0, 0), "dark")],
    }


def leg(side):
    s = 1 if side == "l" else -1
    return {
        f"{side}_hip_ie_link": [("cylinder", (0.04, 0.05), (0, 0, -0.035), (0, 0, 0), "dark")],
        f"{side}_hip_aa_link": [("sphere", (0.05,), (0, 0, 0), (0, 0, 0), "orange")],
        f"{side}_hip_fe_link": [("box", (0.09, 0.08, 0.25), (0, 0, -0.16), (0, 0, 0), "silver")],
        f"{side}_knee_fe_lp": [("cylinder", (0.04, 0.07), (0, 0, 0), Y_CYL, "orange")],
        f"{side}_knee_adj_link": [("box", (0.04, 0.06, 0.06), (0, 0, 0), (0, 0, 0), "dark")],
        f"{side}_knee_fe_ld": [("cylinder", (0.04, 0.07), (0, 0, 0), Y_CYL, "orange"),
                               ("box", (0.08, 0.07, 0.17), (0, s * 0.005, -0.12), (0, 0, 0), "silver")],
        f"{side}_ankle_fe_link": [("cylinder", (0.03, 0.05), (0, 0, 0), Y_CYL, "orange")],
        f"{side}_ankle_ie_link": [("box", SOLE, (0, 0, -0.076 + SOLE[2] / 2), (0, 0, 0), "dark")],
    }


GEOMETRY = {
    "torso_link": [("box", (0.16, 0.26, 0.30), (-0.03, 0, 0.16), (0, 0, 0), "silver"),
                   ("box", (0.12, 0.20, 0.08), (-0.02, 0, -0.03), (0, 0, 0), "dark")],
    "neck_pitch_link": [("box", (0.12, 0.14, 0.12), (0.01, 0, 0.06), (0, 0, 0), "dark")],
    **arm("l"), **arm("r"), **leg("l"), **leg("r"),
}

MATERIALS = {"dark": "0.2 0.2 0.22 1", "silver": "0.75 0.76 0.78 1", "orange": "0.95 0.45 0.1 1"}


def f(x):
    return ("%.10g" % x) if x != 0 else "0"


def v3(t):
    return " ".join(f(x) for x in t)


def geometry_xml(kind, dims):
    if kind == "box":
        return f'<box size="{v3(dims)}"/>'
    if kind == "cylinder":
        return f'<cylinder radius="{f(dims[0])}" length="{f(dims[1])}"/>'
    return f'<sphere radius="{f(dims[0])}"/>'


def link_xml(name):
    out = [f'  <link name="{name}">']
    if name in INERTIAL:
        m, c, (ixx, ixy, ixz, iyy, iyz, izz) = INERTIAL[name]
    else:
        m, c = FRAME_MASS, (0, 0, 0)
        ixx = iyy = izz = FRAME_INERTIA
        ixy = ixz = iyz = 0
    out += [
        "    <inertial>",
        f'      <origin xyz="{v3(c)}" rpy="0 0 0"/>',
        f'      <mass value="{f(m)}"/>',
        f'      <inertia ixx="{f(ixx)}" ixy="{f(ixy)}" ixz="{f(ixz)}" iyy="{f(iyy)}" iyz="{f(iyz)}" izz="{f(izz)}"/>',
        "    </inertial>",
    ]
    for kind, dims, xyz, rpy, mat in GEOMETRY.get(name, []):
        g = geometry_xml(kind, dims)
        origin = f'<origin xyz="{v3(xyz)}" rpy="{v3(rpy)}"/>'
        out += [f"    <visual>{origin}<geometry>{g}</geometry><material name=\"{mat}\"/></visual>",
                f"    <collision>{origin}<geometry>{g}</geometry></collision>"]
    out.append("  </link>")
    return "\n".join(out)


def main():
    lines = ['<?xml version="1.0"?>',
             "<!-- DRACO 3 humanoid, the project's own model. Generated by make_urdf.py; edit the tables there. -->",
             '<robot name="draco3">']
    for mat, rgba in MATERIALS.items():
        lines.append(f'  <material name="{mat}"><color rgba="{rgba}"/></material>')
    links = ["torso_link"]
    for j in REVOLUTE:
        links.append(j[2])
    for j in FIXED:
        links.append(j[2])
    for name in links:
        lines.append(link_xml(name))
    for name, parent, child, xyz, rpy, axis, lo, hi, eff, vel in REVOLUTE:
        lines += [f'  <joint name="{name}" type="revolute">',
                  f'    <parent link="{parent}"/>', f'    <child link="{child}"/>',
                  f'    <origin xyz="{v3(xyz)}" rpy="{v3(rpy)}"/>', f'    <axis xyz="{axis}"/>',
                  f'    <limit lower="{f(lo)}" upper="{f(hi)}" effort="{f(eff)}" velocity="{f(vel)}"/>',
                  "  </joint>"]
    for name, parent, child, xyz, rpy in FIXED:
        lines += [f'  <joint name="{name}" type="fixed">',
                  f'    <parent link="{parent}"/>', f'    <child link="{child}"/>',
                  f'    <origin xyz="{v3(xyz)}" rpy="{v3(rpy)}"/>', "  </joint>"]
    lines.append("</robot>")
    out = pathlib.Path(__file__).with_name("draco3.urdf")
    out.write_text("\n".join(lines) + "\n")
    total = sum(m for m, _, _ in INERTIAL.values())
    print(f"wrote {out}: {len(REVOLUTE)} revolute joints, {len(links)} links, {total:.6f} kg")


if __name__ == "__main__":
    main()
