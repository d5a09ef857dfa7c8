#!/usr/bin/env python3
"""Generates the geta humanoid URDFs (flat feet and geta feet) next to this script.

    python3 env-core/assets/robots/gen_humanoid.py

The robot matches the simulated humanoid of Zheng's dissertation (ch. 2 and 4): 1.70 m, 65 kg,
25 actuated joints (legs 7: hip pitch/roll/yaw, knee pitch, ankle pitch/roll/yaw; arms 4: shoulder
pitch/roll/yaw, elbow pitch; torso 3: pitch/roll/yaw), wrists and neck fixed, floating base at the
pelvis: 31 DOF. Segment masses, centre-of-mass positions and radii of gyration are the male values of

    P. de Leva, "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters",
    Journal of Biomechanics 29(9):1223-1230, 1996, Table 4,

with the lengths scaled from de Leva's 1.741 m stature to 1.70 m, and masses scaled to 65 kg.
Each rotational inertia is diagonal in the segment frame, m * (r * L)^2 with r the radius of
gyration about the sagittal (x), transverse (y) and longitudinal (z) axes (the foot's long
axis is x, so its longitudinal radius goes to x and its sagittal one to y). Bodies between the
joints of a 2- or 3-axis joint group carry 0.05-0.2 kg (taken from the adjacent segment), because
the simulator needs no massless links. Frames: x forward, y left, z up; all joint frames are
axis-aligned in the zero pose (standing straight, arms down).

Only the standard library is used, so the generator runs anywhere.
"""

import os

STATURE = 1.70
MASS = 65.0
SCALE = STATURE / 1.741

# de Leva (1996), Table 4, males: length (mm), mass (% body), CoM (% length from the proximal
# end), radii of gyration (% length): sagittal, transverse, longitudinal.
DE_LEVA = {
    "head": (203.3, 6.94, 59.76, 36.2, 37.6, 31.2),
    "upper_trunk": (170.7, 15.96, 50.66, 50.5, 32.0, 46.5),
    "mid_trunk": (215.5, 16.33, 45.02, 48.2, 38.3, 46.8),
    "lower_trunk": (145.7, 11.17, 61.15, 61.5, 55.1, 58.7),
    "upper_arm": (281.7, 2.71, 57.72, 28.5, 26.9, 15.8),
    "forearm": (268.9, 1.62, 45.74, 27.6, 26.5, 12.1),
    "hand": (86.2, 0.61, 79.00, 62.8, 51.3, 40.1),
    "thigh": (422.2, 14.16, 40.95, 32.9, 32.9, 14.9),
    "shank": (434.0, 4.33, 44.59, 25.5, 24.9, 10.3),
    "foot": (258.1, 1.37, 44.15, 25.7, 24.5, 12.4),
}

# Foot and sole geometry (m). The ankle is the origin of the foot link.
ANKLE_HEIGHT = 0.075  # ankle above the flat sole
SOLE_LENGTH = 0.25
SOLE_WIDTH = 0.10
ANKLE_TO_HEEL = 0.06
ANKLE_TO_TOE = SOLE_LENGTH - ANKLE_TO_HEEL  # 0.19
FOOT_THICKNESS = 0.04  # height of the foot box above the sole
# Geta variant: two transverse tooth plates under heel and toe.
TOOTH_HEIGHT = 0.03
TOOTH_LENGTH = 0.03  # along x; each plate spans the sole width

HIP_HALF_WIDTH = 0.09  # hip joint centres at +-y
SHOULDER_HALF_WIDTH = 0.18
INTERMEDIATE = {"hip": 0.1, "ankle": 0.05, "shoulder": 0.05, "waist": 0.2}

EFFORT = {"hip": 150.0, "knee": 150.0, "ankle": 100.0, "waist": 150.0, "shoulder": 60.0, "elbow": 40.0}
VELOCITY = 10.0
# (lower, upper) in rad for each joint name without the side prefix.
LIMITS = {
    "hip_pitch": (-2.0, 0.6),
    "hip_roll": (-0.5, 0.8),
    "hip_yaw": (-0.8, 0.8),
    "knee_pitch": (0.0, 2.4),
    "ankle_pitch": (-0.9, 0.6),
    "ankle_roll": (-0.4, 0.4),
    "ankle_yaw": (-0.4, 0.4),
    "waist_pitch": (-0.5, 1.2),
    "waist_roll": (-0.5, 0.5),
    "waist_yaw": (-0.8, 0.8),
    "shoulder_pitch": (-3.0, 1.0),
    "shoulder_roll": (-0.3, 3.0),
    "shoulder_yaw": (-1.5, 1.5),
    "elbow_pitch": (-2.5, 0.0),
}


def seg(name):
    length, mass_pct, com_pct, r_sag, r_tra, r_lon = DE_LEVA[name]
    length = length / 1000.0 * SCALE
    return length, mass_pct / 100.0 * MASS, com_pct / 100.0, (r_sag / 100.0, r_tra / 100.0, r_lon / 100.0)


def f(x):
    return f"{x:.6g}"


def v3(v):
    return " ".join(f(x) for x in v)


class Urdf:
    def __init__(self):
        self.parts = []

    def link(self, name, mass, com, inertia, collisions=()):
        ixx, iyy, izz = inertia
        out = [f'  <link name="{name}">']
        out.append(
            f'    <inertial><origin xyz="{v3(com)}"/><mass value="{f(mass)}"/>'
            f'<inertia ixx="{f(ixx)}" ixy="0" ixz="0" iyy="{f(iyy)}" iyz="0" izz="{f(izz)}"/></inertial>'
        )
        for xyz, geom in collisions:
            out.append(f'    <collision><origin xyz="{v3(xyz)}"/><geometry>{geom}</geometry></collision>')
        out.append("  </link>")
        self.parts.append("\n".join(out))

    def joint(self, name, kind, parent, child, xyz, axis=None, limits=None, effort=None):
        out = [f'  <joint name="{name}" type="{kind}">']
        out.append(f'    <parent link="{parent}"/><child link="{child}"/><origin xyz="{v3(xyz)}"/>')
        if axis is not None:
            out.append(f'    <axis xyz="{v3(axis)}"/>')
        if limits is not None:
            lo, hi = limits
            out.append(f'    <limit lower="{f(lo)}" upper="{f(hi)}" effort="{f(effort)}" velocity="{f(VELOCITY)}"/>')
        out.append("  </joint>")
        self.parts.append("\n".join(out))


def segment_link(u, name, segname, down=True, mass_offset=0.0, collision=None):
    """A link for a de Leva segment hanging from its proximal joint (down) or standing on it."""
    length, mass, com_frac, r = seg(segname)
    mass -= mass_offset
    sign = -1.0 if down else 1.0
    com = (0.0, 0.0, sign * com_frac * length)
    inertia = tuple(mass * (ri * length) ** 2 for ri in r)
    u.link(name, mass, com, inertia, [collision] if collision else [])
    return length


def small_link(u, name, mass):
    i = mass * 0.02**2
    u.link(name, mass, (0, 0, 0), (i, i, i))


def capsule(length, radius, down=True):
    z = (-0.5 if down else 0.5) * length
    return (0.0, 0.0, z), f'<capsule radius="{f(radius)}" length="{f(max(length - 2 * radius, 1e-3))}"/>'


def build(feet):
    u = Urdf()
    shank_len, thigh_len = seg("shank")[0], seg("thigh")[0]
    lower_len, mid_len, upper_len = seg("lower_trunk")[0], seg("mid_trunk")[0], seg("upper_trunk")[0]
    head_len = STATURE - ANKLE_HEIGHT - shank_len - thigh_len - lower_len - mid_len - upper_len
    # Pelvis (lower trunk), frame at the mid-hip point; the segment runs up from the hips.
    length, mass, com_frac, r = seg("lower_trunk")
    u.link(
        "pelvis",
        mass,
        (0, 0, (1.0 - com_frac) * length),
        tuple(mass * (ri * length) ** 2 for ri in r),
        [((0, 0, 0.5 * length), f'<box size="{f(0.2)} {f(0.3)} {f(length)}"/>')],
    )
    # Torso: waist pitch, roll, yaw at the top of the lower trunk.
    w = INTERMEDIATE["waist"]
    u.joint("waist_pitch", "revolute", "pelvis", "waist_pitch_link", (0, 0, lower_len), (0, 1, 0),
            LIMITS["waist_pitch"], EFFORT["waist"])
    small_link(u, "waist_pitch_link", w)
    u.joint("waist_roll", "revolute", "waist_pitch_link", "waist_roll_link", (0, 0, 0), (1, 0, 0),
            LIMITS["waist_roll"], EFFORT["waist"])
    small_link(u, "waist_roll_link", w)
    u.joint("waist_yaw", "revolute", "waist_roll_link", "torso", (0, 0, 0), (0, 0, 1),
            LIMITS["waist_yaw"], EFFORT["waist"])
    # Torso = middle + upper trunk, one rigid body; inertia of both about their joint CoM.
    lm, mm, cm, rm = seg("mid_trunk")
    lu, mu, cu, ru = seg("upper_trunk")
    mm -= 2 * w
    zc_m = (1.0 - cm) * lm  # de Leva's trunk CoM fractions run from the upper end
    zc_u = lm + (1.0 - cu) * lu
    mt = mm + mu
    zc = (mm * zc_m + mu * zc_u) / mt
    it = [mm * (a * lm) ** 2 + mu * (b * lu) ** 2 for a, b in zip(rm, ru, strict=True)]
    for k in (0, 1):  # parallel axis about x and y
        it[k] += mm * (zc_m - zc) ** 2 + mu * (zc_u - zc) ** 2
    u.link("torso", mt, (0, 0, zc), tuple(it),
           [((0, 0, 0.5 * (lm + lu)), f'<capsule radius="0.12" length="{f(lm + lu - 0.24)}"/>')])
    # Head: fixed on the torso (the neck is not actuated).
    u.joint("neck", "fixed", "torso", "head", (0, 0, mid_len + upper_len))
    hl, hm, hc, hr = seg("head")
    u.link("head", hm, (0, 0, (1.0 - hc) * head_len), tuple(hm * (ri * head_len) ** 2 for ri in hr),
           [((0, 0, 0.5 * head_len), f'<sphere radius="{f(0.5 * head_len * 0.9)}"/>')])
    for side, sy in (("l", 1.0), ("r", -1.0)):
        arm(u, side, sy, mid_len + upper_len - 0.03)
        leg(u, side, sy, feet)
    header = (
        "<?xml version=\"1.0\"?>\n"
        "<!-- The geta humanoid, " + ("geta" if feet == "geta" else "flat") + " feet. Generated by\n"
        "     env-core/assets/robots/gen_humanoid.py; do not edit by hand.\n"
        "     Segment inertial parameters: P. de Leva, \"Adjustments to Zatsiorsky-Seluyanov's segment\n"
        "     inertia parameters\", J. Biomech. 29(9):1223-1230, 1996 (Table 4, males), scaled to\n"
        f"     {STATURE} m and {MASS} kg. Sole {SOLE_LENGTH} x {SOLE_WIDTH} m, ankle {ANKLE_TO_HEEL} m from\n"
        f"     the heel, {ANKLE_TO_TOE} m from the toe, {ANKLE_HEIGHT} m above the flat sole."
        + (f"\n     Geta tooth plates: {TOOTH_HEIGHT} m high, {TOOTH_LENGTH} m long, under heel and toe."
           if feet == "geta" else "")
        + " -->\n"
    )
    return header + f'<robot name="geta_humanoid_{feet}">\n' + "\n".join(u.parts) + "\n</robot>\n"


def arm(u, side, sy, shoulder_z):
    s = INTERMEDIATE["shoulder"]
    p = f"{side}_"
    u.joint(p + "shoulder_pitch", "revolute", "torso", p + "shoulder_pitch_link",
            (0, sy * SHOULDER_HALF_WIDTH, shoulder_z), (0, 1, 0), LIMITS["shoulder_pitch"], EFFORT["shoulder"])
    small_link(u, p + "shoulder_pitch_link", s)
    roll = LIMITS["shoulder_roll"] if sy > 0 else (-LIMITS["shoulder_roll"][1], -LIMITS["shoulder_roll"][0])
    u.joint(p + "shoulder_roll", "revolute", p + "shoulder_pitch_link", p + "shoulder_roll_link",
            (0, 0, 0), (1, 0, 0), roll, EFFORT["shoulder"])
    small_link(u, p + "shoulder_roll_link", s)
    u.joint(p + "shoulder_yaw", "revolute", p + "shoulder_roll_link", p + "upper_arm",
            (0, 0, 0), (0, 0, 1), LIMITS["shoulder_yaw"], EFFORT["shoulder"])
    ua = seg("upper_arm")[0]
    segment_link(u, p + "upper_arm", "upper_arm", mass_offset=2 * s, collision=capsule(ua, 0.045))
    u.joint(p + "elbow_pitch", "revolute", p + "upper_arm", p + "forearm", (0, 0, -ua), (0, 1, 0),
            LIMITS["elbow_pitch"], EFFORT["elbow"])
    fa = seg("forearm")[0]
    segment_link(u, p + "forearm", "forearm", collision=capsule(fa, 0.04))
    u.joint(p + "wrist", "fixed", p + "forearm", p + "hand", (0, 0, -fa))
    hl = seg("hand")[0]
    segment_link(u, p + "hand", "hand", collision=((0, 0, -0.5 * hl), f'<sphere radius="{f(0.045)}"/>'))


def leg(u, side, sy, feet):
    h = INTERMEDIATE["hip"]
    a = INTERMEDIATE["ankle"]
    p = f"{side}_"
    mirror = (lambda lim: lim) if sy > 0 else (lambda lim: (-lim[1], -lim[0]))
    u.joint(p + "hip_pitch", "revolute", "pelvis", p + "hip_pitch_link", (0, sy * HIP_HALF_WIDTH, 0),
            (0, 1, 0), LIMITS["hip_pitch"], EFFORT["hip"])
    small_link(u, p + "hip_pitch_link", h)
    u.joint(p + "hip_roll", "revolute", p + "hip_pitch_link", p + "hip_roll_link", (0, 0, 0), (1, 0, 0),
            mirror(LIMITS["hip_roll"]), EFFORT["hip"])
    small_link(u, p + "hip_roll_link", h)
    u.joint(p + "hip_yaw", "revolute", p + "hip_roll_link", p + "thigh", (0, 0, 0), (0, 0, 1),
            mirror(LIMITS["hip_yaw"]), EFFORT["hip"])
    tl = seg("thigh")[0]
    segment_link(u, p + "thigh", "thigh", mass_offset=2 * h, collision=capsule(tl, 0.07))
    u.joint(p + "knee_pitch", "revolute", p + "thigh", p + "shank", (0, 0, -tl), (0, 1, 0),
            LIMITS["knee_pitch"], EFFORT["knee"])
    sl = seg("shank")[0]
    segment_link(u, p + "shank", "shank", collision=capsule(sl, 0.055))
    u.joint(p + "ankle_pitch", "revolute", p + "shank", p + "ankle_pitch_link", (0, 0, -sl), (0, 1, 0),
            LIMITS["ankle_pitch"], EFFORT["ankle"])
    small_link(u, p + "ankle_pitch_link", a)
    u.joint(p + "ankle_roll", "revolute", p + "ankle_pitch_link", p + "ankle_roll_link", (0, 0, 0),
            (1, 0, 0), mirror(LIMITS["ankle_roll"]), EFFORT["ankle"])
    small_link(u, p + "ankle_roll_link", a)
    u.joint(p + "ankle_yaw", "revolute", p + "ankle_roll_link", p + "foot", (0, 0, 0), (0, 0, 1),
            mirror(LIMITS["ankle_yaw"]), EFFORT["ankle"])
    # Foot: a box whose bottom face is the sole (flat) or the plane the tooth plates stand on.
    length, mass, com_frac, r = seg("foot")
    mass -= 2 * a
    xc = -ANKLE_TO_HEEL + com_frac * SOLE_LENGTH
    inertia = (mass * (r[2] * length) ** 2, mass * (r[0] * length) ** 2, mass * (r[1] * length) ** 2)
    x_mid = 0.5 * (ANKLE_TO_TOE - ANKLE_TO_HEEL)
    box = ((x_mid, 0, -ANKLE_HEIGHT + 0.5 * FOOT_THICKNESS),
           f'<box size="{f(SOLE_LENGTH)} {f(SOLE_WIDTH)} {f(FOOT_THICKNESS)}"/>')
    cols = [box]
    if feet == "geta":
        z = -ANKLE_HEIGHT - 0.5 * TOOTH_HEIGHT
        size = f'<box size="{f(TOOTH_LENGTH)} {f(SOLE_WIDTH)} {f(TOOTH_HEIGHT)}"/>'
        cols.append(((-ANKLE_TO_HEEL + 0.5 * TOOTH_LENGTH, 0, z), size))
        cols.append(((ANKLE_TO_TOE - 0.5 * TOOTH_LENGTH, 0, z), size))
    u.link(p + "foot", mass, (xc, 0, -0.5 * ANKLE_HEIGHT), inertia, cols)


if __name__ == "__main__":
    here = os.path.dirname(os.path.abspath(__file__))
    for feet in ("flat", "geta"):
        path = os.path.join(here, f"geta_humanoid_{feet}.urdf")
        with open(path, "w") as fh:
            fh.write(build(feet))
        print("wrote", path)
