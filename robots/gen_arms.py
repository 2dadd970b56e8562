#!/usr/bin/env python3
"""Writes robots/panda_like.urdf, robots/ur5e_like.urdf and robots/table.urdf.

Every number comes from the tables below; robots/README.md says where each
table comes from. Collision and visual geometry are primitives chosen for this
project (capsules, cylinders, boxes), described in the WORLD frame at the zero
configuration (where they are easy to reason about) and converted here into
each link's frame. Inertials: masses as cited; centres of mass and inertia
tensors are estimated from the primitives (solid bodies of uniform density)
unless the maker publishes them (UR5e centres of mass).

Run: python3 robots/gen_arms.py   (writes next to this script)
"""
import math
import os

PI = math.pi


# ---------------------------------------------------------------- small maths
def mat_mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def mat_vec(a, v):
    return [sum(a[i][k] * v[k] for k in range(3)) for i in range(3)]


def transpose(a):
    return [[a[j][i] for j in range(3)] for i in range(3)]


def rx(t):
    c, s = math.cos(t), math.sin(t)
    return [[1, 0, 0], [0, c, -s], [0, s, c]]


def ry(t):
    c, s = math.cos(t), math.sin(t)
    return [[c, 0, s], [0, 1, 0], [-s, 0, c]]


def rz(t):
    c, s = math.cos(t), math.sin(t)
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def rpy_to_mat(r, p, y):
    # URDF: fixed-axis roll, pitch, yaw = Rz(y) Ry(p) Rx(r)
    return mat_mul(rz(y), mat_mul(ry(p), rx(r)))


def mat_to_rpy(m):
    # inverse of rpy_to_mat
    p = math.asin(max(-1.0, min(1.0, -m[2][0])))
    if abs(m[2][0]) < 1.0 - 1e-9:
        r = math.atan2(m[2][1], m[2][2])
        y = math.atan2(m[1][0], m[0][0])
    else:
        r = 0.0
        y = math.atan2(-m[0][1], m[1][1])
    return r, p, y


def sub(a, b):
    return [a[i] - b[i] for i in range(3)]


def add(a, b):
    return [a[i] + b[i] for i in range(3)]


def scale(a, s):
    return [x * s for x in a]


def norm(a):
    return math.sqrt(sum(x * x for x in a))


def rot_z_to(d):
    """A rotation whose z axis is the unit vector d."""
    d = scale(d, 1.0 / norm(d))
    helper = [1, 0, 0] if abs(d[0]) < 0.9 else [0, 1, 0]
    x = sub(helper, scale(d, sum(helper[i] * d[i] for i in range(3))))
    x = scale(x, 1.0 / norm(x))
    y = [d[1] * x[2] - d[2] * x[1], d[2] * x[0] - d[0] * x[2], d[0] * x[1] - d[1] * x[0]]
    return [[x[0], y[0], d[0]], [x[1], y[1], d[1]], [x[2], y[2], d[2]]]


def clean(x):
    return 0.0 if abs(x) < 1e-12 else x


def fmt(v):
    out = []
    for x in v:
        x = round(x, 9)
        if x == 0:
            x = 0.0
        out.append(repr(x))
    return " ".join(out)


# ------------------------------------------------------------- shape library
class Shape:
    """A primitive in world coordinates at the zero configuration.

    kind: 'capsule' (a, b = segment end points, r), 'cylinder' (a, b = axis end
    points, r), 'box' (centre, size, rotation = identity in world).
    """

    def __init__(self, kind, a=None, b=None, r=None, centre=None, size=None):
        self.kind, self.a, self.b, self.r, self.centre, self.size = kind, a, b, r, centre, size

    def volume(self):
        if self.kind == "capsule":
            return PI * self.r ** 2 * norm(sub(self.b, self.a)) + 4.0 / 3.0 * PI * self.r ** 3
        if self.kind == "cylinder":
            return PI * self.r ** 2 * norm(sub(self.b, self.a))
        return self.size[0] * self.size[1] * self.size[2]

    def centroid(self):
        if self.kind == "box":
            return self.centre
        return scale(add(self.a, self.b), 0.5)

    def local_inertia(self, m):
        """Principal inertia (about the centroid) in the shape frame (z = axis)."""
        if self.kind == "box":
            x, y, z = self.size
            return [m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12]
        h = norm(sub(self.b, self.a))
        r = self.r
        if self.kind == "capsule":
            # cylinder of length h + r (a conservative simplification of the caps)
            h = h + r
        return [m * (3 * r * r + h * h) / 12, m * (3 * r * r + h * h) / 12, m * r * r / 2]

    def frame(self):
        if self.kind == "box":
            return [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
        return rot_z_to(sub(self.b, self.a))


def inertia_about(shapes, mass, com_world):
    """Inertia tensor (world axes) of shapes sharing `mass` by volume, about com_world."""
    vols = [s.volume() for s in shapes]
    vt = sum(vols)
    tensor = [[0.0] * 3 for _ in range(3)]
    for s, v in zip(shapes, vols):
        m = mass * v / vt
        p = s.local_inertia(m)
        r = s.frame()
        i_local = [[p[0], 0, 0], [0, p[1], 0], [0, 0, p[2]]]
        i_world = mat_mul(r, mat_mul(i_local, transpose(r)))
        d = sub(s.centroid(), com_world)
        dd = sum(x * x for x in d)
        for i in range(3):
            for j in range(3):
                tensor[i][j] += i_world[i][j] + m * ((dd if i == j else 0.0) - d[i] * d[j])
    return tensor


def centroid_of(shapes):
    vols = [s.volume() for s in shapes]
    vt = sum(vols)
    c = [0.0, 0.0, 0.0]
    for s, v in zip(shapes, vols):
        c = add(c, scale(s.centroid(), v / vt))
    return c


# ----------------------------------------------------------------- URDF text
def geometry_xml(shape, R_link, p_link, material=None, tag="collision"):
    """Shape in the frame of a link whose world pose at zero is (R_link, p_link)."""
    Rt = transpose(R_link)
    if shape.kind == "box":
        c = mat_vec(Rt, sub(shape.centre, p_link))
        rot = Rt
        geo = f'<box size="{fmt(shape.size)}"/>'
    else:
        c = mat_vec(Rt, sub(shape.centroid(), p_link))
        rot = mat_mul(Rt, shape.frame())
        length = norm(sub(shape.b, shape.a))
        geo = f'<{shape.kind} radius="{shape.r}" length="{round(length, 6)}"/>'
    mat = f'\n      <material name="{material}"/>' if (material and tag == "visual") else ""
    return (
        f"    <{tag}>\n"
        f'      <origin xyz="{fmt(c)}" rpy="{fmt(mat_to_rpy(rot))}"/>\n'
        f"      <geometry>{geo}</geometry>{mat}\n"
        f"    </{tag}>\n"
    )


def link_xml(name, shapes, R_link, p_link, mass, com_world=None, material="grey", comment=None):
    out = f'  <link name="{name}">\n'
    if comment:
        out += f"    <!-- {comment} -->\n"
    if mass is not None and shapes:
        com = com_world if com_world is not None else centroid_of(shapes)
        iw = inertia_about(shapes, mass, com)
        il = mat_mul(transpose(R_link), mat_mul(iw, R_link))
        c = mat_vec(transpose(R_link), sub(com, p_link))
        out += (
            "    <inertial>\n"
            f'      <origin xyz="{fmt(c)}" rpy="0 0 0"/>\n'
            f'      <mass value="{mass}"/>\n'
            f'      <inertia ixx="{clean(il[0][0]):.6g}" ixy="{clean(il[0][1]):.6g}" ixz="{clean(il[0][2]):.6g}" '
            f'iyy="{clean(il[1][1]):.6g}" iyz="{clean(il[1][2]):.6g}" izz="{clean(il[2][2]):.6g}"/>\n'
            "    </inertial>\n"
        )
    for s in shapes:
        out += geometry_xml(s, R_link, p_link, material, "visual")
    for s in shapes:
        out += geometry_xml(s, R_link, p_link, None, "collision")
    out += "  </link>\n"
    return out


def joint_xml(name, kind, parent, child, xyz, rpy, axis=(0, 0, 1), limit=None):
    out = f'  <joint name="{name}" type="{kind}">\n'
    out += f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
    out += f'    <origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>\n'
    if kind != "fixed":
        out += f'    <axis xyz="{fmt(axis)}"/>\n'
    if limit:
        lo, hi, vel, eff = limit
        out += f'    <limit lower="{lo}" upper="{hi}" velocity="{vel}" effort="{eff}"/>\n'
    out += "  </joint>\n"
    return out


def dh_origin(a, alpha, d):
    """Origin of a joint frame after Rx(alpha) Tx(a) Tz(d) (Craig / modified DH)."""
    return [a, -math.sin(alpha) * d, math.cos(alpha) * d], [alpha, 0.0, 0.0]


def zero_pose_frames(origins):
    """World rotation and position of each joint frame at q = 0."""
    R = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    p = [0.0, 0.0, 0.0]
    frames = []
    for xyz, rpy in origins:
        p = add(p, mat_vec(R, xyz))
        R = mat_mul(R, rpy_to_mat(*rpy))
        frames.append((R, p))
    return frames


MATERIALS = """  <material name="grey"><color rgba="0.75 0.75 0.78 1"/></material>
  <material name="white"><color rgba="0.95 0.95 0.95 1"/></material>
  <material name="dark"><color rgba="0.2 0.2 0.22 1"/></material>
  <material name="blue"><color rgba="0.35 0.55 0.8 1"/></material>
  <material name="wood"><color rgba="0.7 0.55 0.35 1"/></material>
"""


def Cap(a, b, r):
    return Shape("capsule", a=a, b=b, r=r)


def Cyl(a, b, r):
    return Shape("cylinder", a=a, b=b, r=r)


def Box(c, s):
    return Shape("box", centre=c, size=s)


# --------------------------------------------------------------------- Panda
# Modified (Craig) DH parameters: a_{i-1}, d_i, alpha_{i-1}  [Franka docs]
PANDA_DH = [
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -PI / 2),
    (0.0, 0.316, PI / 2),
    (0.0825, 0.0, PI / 2),
    (-0.0825, 0.384, -PI / 2),
    (0.0, 0.0, PI / 2),
    (0.088, 0.0, PI / 2),
]
PANDA_FLANGE_D = 0.107
PANDA_Q_MIN = [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]
PANDA_Q_MAX = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973]
PANDA_DQ_MAX = [2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100]
PANDA_TAU_MAX = [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]
# Link masses identified by Gaz, Cognetti, Oliva, Robuffo Giordano, De Luca (2019)
PANDA_MASS = [4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522]
PANDA_BASE_MASS = 2.8  # estimate (fixed to the world; does not affect dynamics)
PANDA_HAND_MASS = 0.73  # Franka Hand datasheet weight


def panda_shapes():
    """The Panda's collision primitives, world coordinates at q = 0 (estimates, see README)."""
    return {
        "panda_link0": [Cyl([0, 0, 0], [0, 0, 0.14], 0.09), Box([-0.06, 0, 0.05], [0.14, 0.16, 0.1])],
        "panda_link1": [Cap([0, 0, 0.19], [0, 0, 0.28], 0.07)],
        "panda_link2": [Cyl([0, -0.07, 0.333], [0, 0.07, 0.333], 0.07), Cap([0, 0, 0.333], [0, 0, 0.48], 0.065)],
        "panda_link3": [Cap([0, 0, 0.54], [0, 0, 0.649], 0.065), Cap([0, 0, 0.649], [0.0825, 0, 0.649], 0.06)],
        "panda_link4": [Cyl([0.0825, -0.065, 0.649], [0.0825, 0.065, 0.649], 0.065),
                        Cap([0.0825, 0, 0.649], [0, 0, 0.76], 0.06)],
        "panda_link5": [Cap([0, 0, 0.80], [0, 0, 0.98], 0.06), Cap([0, 0.07, 0.78], [0, 0.07, 0.92], 0.035)],
        "panda_link6": [Cyl([0, -0.06, 1.033], [0, 0.06, 1.033], 0.06), Cap([0.0, 0, 1.033], [0.088, 0, 1.033], 0.05)],
        "panda_link7": [Cyl([0.088, 0, 0.926], [0.088, 0, 0.99], 0.05)],
        "panda_hand": [Box([0.088, 0, 0.926 - 0.04], [0.06, 0.2, 0.08])],
    }


def panda():
    origins = []
    for a, d, alpha in PANDA_DH:
        origins.append(dh_origin(a, alpha, d))
    frames = zero_pose_frames(origins)
    # world points at q = 0 (see README): joint frame origins
    # j1,j2 (0,0,0.333); j3 (0,0,0.649); j4 (0.0825,0,0.649); j5,j6 (0,0,1.033); j7 (0.088,0,1.033)
    # flange (0.088, 0, 0.926)
    shapes = panda_shapes()
    names = [f"panda_link{i}" for i in range(8)]
    out = '<?xml version="1.0"?>\n'
    out += "<!-- Franka-Panda-like 7-DOF arm written for safehri by robots/gen_arms.py; sources in robots/README.md -->\n"
    out += '<robot name="panda_like">\n' + MATERIALS
    ident = ([[1, 0, 0], [0, 1, 0], [0, 0, 1]], [0.0, 0.0, 0.0])
    out += link_xml("panda_link0", shapes["panda_link0"], *ident, PANDA_BASE_MASS, material="white",
                    comment="base, fixed to the world; mass estimated")
    for i in range(7):
        R, p = frames[i]
        out += link_xml(names[i + 1], shapes[names[i + 1]], R, p, PANDA_MASS[i],
                        material="white" if i % 2 == 0 else "grey",
                        comment=f"mass: Gaz et al. 2019; centre of mass and inertia estimated from the primitives")
    # fixed flange and hand
    R7, p7 = frames[6]
    flange_p = add(p7, mat_vec(R7, [0, 0, PANDA_FLANGE_D]))
    hand_R = mat_mul(R7, rz(-PI / 4))  # the Franka Hand mounts rotated by -45 deg about the flange axis
    out += link_xml("panda_hand", shapes["panda_hand"], hand_R, flange_p, PANDA_HAND_MASS, material="dark",
                    comment="tool: a box the size of a closed Franka Hand; mass from its datasheet")
    out += '  <link name="panda_tcp"/>\n'
    for i in range(7):
        xyz, rpy = origins[i]
        lim = (PANDA_Q_MIN[i], PANDA_Q_MAX[i], PANDA_DQ_MAX[i], PANDA_TAU_MAX[i])
        out += joint_xml(f"panda_joint{i + 1}", "revolute", names[i], names[i + 1], xyz, rpy, limit=lim)
    out += joint_xml("panda_hand_joint", "fixed", "panda_link7", "panda_hand", [0, 0, PANDA_FLANGE_D], [0, 0, -PI / 4])
    out += joint_xml("panda_tcp_joint", "fixed", "panda_hand", "panda_tcp", [0, 0, 0.1034], [0, 0, 0])
    out += "</robot>\n"
    return out


# --------------------------------------------------------------------- UR5e
# Standard DH parameters (a_i, d_i, alpha_i) [Universal Robots, DH parameters article]
UR_DH = [
    (0.0, 0.1625, PI / 2),
    (-0.425, 0.0, 0.0),
    (-0.3922, 0.0, 0.0),
    (0.0, 0.1333, PI / 2),
    (0.0, 0.0997, -PI / 2),
    (0.0, 0.0996, 0.0),
]
UR_MASS = [3.761, 8.058, 2.846, 1.37, 1.3, 0.365]
# centres of mass in the DH frame of each link (after its full DH transform)
UR_COM_DH = [
    [0.0, -0.02561, 0.00193],
    [0.2125, 0.0, 0.11336],
    [0.15, 0.0, 0.0265],
    [0.0, -0.0018, 0.01634],
    [0.0, 0.0018, 0.01634],
    [0.0, 0.0, -0.001159],
]
UR_Q = 2 * PI  # +-360 deg on every joint (UR5e technical specifications)
UR_DQ = PI  # 180 deg/s on every joint (UR5e technical specifications)
UR_TAU = [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]  # size-3 / size-1 joints
UR_BASE_MASS = 2.0  # estimate (fixed to the world)


def ur5e():
    # joint i origin in the frame of link i-1 = Tx(a_{i-1}) Rx(alpha_{i-1}) Tz(d_i)
    origins = []
    prev_a, prev_alpha = 0.0, 0.0
    for a, d, alpha in UR_DH:
        origins.append(dh_origin(prev_a, prev_alpha, d))
        prev_a, prev_alpha = a, alpha
    frames = zero_pose_frames(origins)
    # zero pose (world): j1 (0,0,0.1625) axis z; j2 same point axis -y; j3 (-0.425,0,0.1625);
    # j4 (-0.8172,-0.1333,0.1625); j5 (-0.8172,-0.1333,0.0628) axis -z; j6 (-0.8172,-0.2329,0.0628) axis -y
    x3 = -0.425
    x4 = -0.8172
    shapes = {
        "base_link": [Cyl([0, 0, 0], [0, 0, 0.09], 0.075)],
        "shoulder_link": [Cyl([0, 0, 0.09], [0, 0, 0.2225], 0.065)],
        "upper_arm_link": [Cyl([0, 0.07, 0.1625], [0, -0.07, 0.1625], 0.065),
                           Cap([-0.06, 0, 0.1625], [x3 + 0.06, 0, 0.1625], 0.05)],
        "forearm_link": [Cyl([x3, 0.06, 0.1625], [x3, -0.06, 0.1625], 0.055),
                         Cap([x3, 0, 0.1625], [x4, 0, 0.1625], 0.04),
                         Cap([x4, 0, 0.1625], [x4, -0.1333 + 0.045, 0.1625], 0.045)],
        "wrist_1_link": [Cap([x4, -0.1333, 0.1625], [x4, -0.1333, 0.0628 + 0.045], 0.045)],
        "wrist_2_link": [Cap([x4, -0.1333, 0.0628], [x4, -0.2329 + 0.045, 0.0628], 0.045)],
        "wrist_3_link": [Cyl([x4, -0.2329 + 0.04, 0.0628], [x4, -0.2329, 0.0628], 0.0375)],
    }
    names = ["base_link", "shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link",
             "wrist_3_link"]
    jnames = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
              "wrist_3_joint"]
    out = '<?xml version="1.0"?>\n'
    out += "<!-- UR5e-like 6-DOF arm written for safehri by robots/gen_arms.py; sources in robots/README.md -->\n"
    out += '<robot name="ur5e_like">\n' + MATERIALS
    ident = ([[1, 0, 0], [0, 1, 0], [0, 0, 1]], [0.0, 0.0, 0.0])
    out += link_xml("base_link", shapes["base_link"], *ident, UR_BASE_MASS, material="dark",
                    comment="base, fixed to the world; mass estimated")
    for i in range(6):
        R, p = frames[i]
        a, d, alpha = UR_DH[i]
        # DH frame of link i = joint frame i * Tx(a_i) Rx(alpha_i)
        R_dh = mat_mul(R, rx(alpha))
        p_dh = add(p, mat_vec(R, [a, 0, 0]))
        com_world = add(p_dh, mat_vec(R_dh, UR_COM_DH[i]))
        out += link_xml(names[i + 1], shapes[names[i + 1]], R, p, UR_MASS[i], com_world=com_world,
                        material="blue" if i in (0, 3, 5) else "grey",
                        comment="mass and centre of mass: Universal Robots DH article; inertia estimated from the primitives")
    out += '  <link name="flange"/>\n  <link name="tool0"/>\n'
    for i in range(6):
        xyz, rpy = origins[i]
        lim = (-UR_Q, UR_Q, UR_DQ, UR_TAU[i])
        out += joint_xml(jnames[i], "revolute", names[i], names[i + 1], xyz, rpy, limit=lim)
    # tool0 = DH frame of link 6 (a6 = 0, alpha6 = 0): the flange
    out += joint_xml("flange_joint", "fixed", "wrist_3_link", "flange", [0, 0, 0], [0, 0, 0])
    out += joint_xml("tool0_joint", "fixed", "flange", "tool0", [0, 0, 0], [0, 0, 0])
    out += "</robot>\n"
    return out


# --------------------------------------------------------------------- table
TABLE = dict(length=1.2, width=0.8, height=0.75, top=0.04, leg=0.025)


def table():
    L, W, H, T, r = TABLE["length"], TABLE["width"], TABLE["height"], TABLE["top"], TABLE["leg"]
    shapes = [Box([0, 0, H - T / 2], [L, W, T])]
    for sx in (-1, 1):
        for sy in (-1, 1):
            x, y = sx * (L / 2 - 0.06), sy * (W / 2 - 0.06)
            shapes.append(Cyl([x, y, 0.0], [x, y, H - T], r))
    out = '<?xml version="1.0"?>\n'
    out += "<!-- A static work table for safehri (robots/gen_arms.py); origin on the floor under the top's centre -->\n"
    out += '<robot name="table">\n' + MATERIALS
    ident = ([[1, 0, 0], [0, 1, 0], [0, 0, 1]], [0.0, 0.0, 0.0])
    out += link_xml("table", shapes, *ident, 25.0, material="wood",
                    comment="a generic 1.2 m x 0.8 m x 0.75 m work table; mass estimated")
    out += "</robot>\n"
    return out


def self_check():
    # rpy round trip
    import random
    rnd = random.Random(1)
    for _ in range(200):
        m = rpy_to_mat(rnd.uniform(-3, 3), rnd.uniform(-1.5, 1.5), rnd.uniform(-3, 3))
        m2 = rpy_to_mat(*mat_to_rpy(m))
        assert max(abs(m[i][j] - m2[i][j]) for i in range(3) for j in range(3)) < 1e-9
    # flange positions at q = 0
    f = zero_pose_frames([dh_origin(a, al, d) for a, d, al in PANDA_DH])
    R7, p7 = f[6]
    flange = add(p7, mat_vec(R7, [0, 0, PANDA_FLANGE_D]))
    assert norm(sub(flange, [0.088, 0.0, 0.926])) < 1e-9, flange
    origins, pa, pal = [], 0.0, 0.0
    for a, d, al in UR_DH:
        origins.append(dh_origin(pa, pal, d))
        pa, pal = a, al
    R6, p6 = zero_pose_frames(origins)[5]
    assert norm(sub(p6, [-0.8172, -0.2329, 0.0628])) < 1e-9, p6


if __name__ == "__main__":
    self_check()
    here = os.path.dirname(os.path.abspath(__file__))
    for name, text in (("panda_like.urdf", panda()), ("ur5e_like.urdf", ur5e()), ("table.urdf", table())):
        with open(os.path.join(here, name), "w") as f:
            f.write(text)
        print("wrote", name)
