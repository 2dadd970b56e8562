#!/usr/bin/env python3
"""Writes robots/panda_mesh/: a Panda description laid out as Franka's own
`franka_description` package is, for testing safehri on what a user brings.

What makes it "real" rather than `panda_like.urdf`:
- a ROS package (package.xml) whose URDF names its meshes by `package://`;
- every collider is an OBJ triangle mesh (about 1,000-3,000 triangles a link),
  no primitive anywhere;
- the flange link `panda_link8`, the hand mounted at -45 degrees, and the two
  fingers on prismatic joints (0-0.04 m, 0.2 m/s), the second a mimic of the
  first, light finger links (15 g) as in the maker's description;
- no TCP link: which link is the tool is left to the loader (or a scenario's
  `robot.tool_link`).

Kinematics and limits are the published ones (robots/README.md); the mesh
shapes are the same estimated primitives as panda_like.urdf, tessellated here
(nothing copied from any maker's file). Run: python3 robots/gen_panda_mesh.py
"""

import math
import os

import gen_arms as g

HERE = os.path.dirname(os.path.abspath(__file__))
PACKAGE = "panda_mesh_description"
OUT = os.path.join(HERE, "panda_mesh")

# Franka Hand geometry (estimates from its data sheet drawing): the body to
# 0.066 m below the flange, fingers from 0.0584 m (their joint frame) 0.054 m
# long; TCP at 0.1034 m (Franka documentation).
HAND_BODY = (0.06, 0.2, 0.066)
FINGER_Z = 0.0584
FINGER_SIZE = (0.02, 0.02, 0.054)
FINGER_RANGE = (0.0, 0.04, 0.2, 20.0)  # m, m, m/s, N (Franka Hand data sheet)
FINGER_MASS = 0.015  # kg


def ring(a, u, v, r, n):
    return [[a[k] + r * (math.cos(2 * math.pi * i / n) * u[k] + math.sin(2 * math.pi * i / n) * v[k])
             for k in range(3)] for i in range(n)]


def basis(axis):
    """Two unit vectors orthogonal to `axis` and to each other."""
    w = g.scale(axis, 1.0 / g.norm(axis))
    t = [1.0, 0.0, 0.0] if abs(w[0]) < 0.9 else [0.0, 1.0, 0.0]
    u = g.sub(t, g.scale(w, sum(t[k] * w[k] for k in range(3))))
    u = g.scale(u, 1.0 / g.norm(u))
    v = [w[1] * u[2] - w[2] * u[1], w[2] * u[0] - w[0] * u[2], w[0] * u[1] - w[1] * u[0]]
    return w, u, v


class Mesh:
    def __init__(self):
        self.v, self.f = [], []

    def add_rings(self, rings, cap_a=None, cap_b=None):
        """Quads between consecutive rings; optional apex or fan caps."""
        base = len(self.v)
        n = len(rings[0])
        for rg in rings:
            self.v.extend(rg)
        for j in range(len(rings) - 1):
            for i in range(n):
                a, b = base + j * n + i, base + j * n + (i + 1) % n
                c, d = a + n, b + n
                self.f += [(a, c, b), (b, c, d)]
        for cap, first in ((cap_a, True), (cap_b, False)):
            if cap is None:
                continue
            k = len(self.v)
            self.v.append(cap)
            off = base if first else base + (len(rings) - 1) * n
            for i in range(n):
                a, b = off + i, off + (i + 1) % n
                self.f.append((k, b, a) if first else (k, a, b))

    def cylinder(self, a, b, r, n=40, rows=6):
        w, u, v = basis(g.sub(b, a))
        rings = [ring(g.add(a, g.scale(g.sub(b, a), j / rows)), u, v, r, n) for j in range(rows + 1)]
        self.add_rings(rings, cap_a=a, cap_b=b)

    def capsule(self, a, b, r, n=40, lat=10, rows=6):
        w, u, v = basis(g.sub(b, a))
        rings = []
        for j in range(1, lat + 1):  # cap at a, from the pole towards the equator
            t = math.pi / 2 * j / lat
            rings.append(ring(g.add(a, g.scale(w, -r * math.cos(t))), u, v, r * math.sin(t), n))
        for j in range(1, rows):
            rings.append(ring(g.add(a, g.scale(g.sub(b, a), j / rows)), u, v, r, n))
        for j in range(lat, 0, -1):
            t = math.pi / 2 * j / lat
            rings.append(ring(g.add(b, g.scale(w, r * math.cos(t))), u, v, r * math.sin(t), n))
        self.add_rings(rings, cap_a=g.add(a, g.scale(w, -r)), cap_b=g.add(b, g.scale(w, r)))

    def box(self, c, s, R=None, div=4):
        """A box as six subdivided faces; R rotates the box's axes (columns)."""
        R = R or [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
        for axis in range(3):
            for sign in (-1.0, 1.0):
                o1, o2 = (axis + 1) % 3, (axis + 2) % 3
                base = len(self.v)
                for i in range(div + 1):
                    for j in range(div + 1):
                        p = [0.0, 0.0, 0.0]
                        p[axis] = sign * s[axis] / 2
                        p[o1] = (i / div - 0.5) * s[o1]
                        p[o2] = (j / div - 0.5) * s[o2]
                        self.v.append(g.add(c, g.mat_vec(R, p)))
                for i in range(div):
                    for j in range(div):
                        a = base + i * (div + 1) + j
                        b, cc, d = a + 1, a + div + 1, a + div + 2
                        self.f += [(a, cc, b), (b, cc, d)] if sign > 0 else [(a, b, cc), (b, d, cc)]

    def from_shapes(self, shapes):
        for s in shapes:
            if s.kind == "capsule":
                self.capsule(s.a, s.b, s.r)
            elif s.kind == "cylinder":
                self.cylinder(s.a, s.b, s.r)
            else:
                self.box(s.centre, s.size)
        return self

    def to_link(self, R, p):
        """Moves world coordinates at q = 0 into a link frame (R, p)."""
        Rt = g.transpose(R)
        self.v = [g.mat_vec(Rt, g.sub(x, p)) for x in self.v]
        return self

    def obj(self, name):
        out = [f"# {name}: collision mesh written for safehri by robots/gen_panda_mesh.py", f"o {name}"]
        out += [f"v {x[0]:.6f} {x[1]:.6f} {x[2]:.6f}" for x in self.v]
        out += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in self.f]
        return "\n".join(out) + "\n"


def inertial(mass, com, diag):
    return (
        "    <inertial>\n"
        f'      <origin xyz="{g.fmt(com)}" rpy="0 0 0"/>\n'
        f'      <mass value="{mass}"/>\n'
        f'      <inertia ixx="{diag[0]:.6g}" ixy="0" ixz="0" iyy="{diag[1]:.6g}" iyz="0" izz="{diag[2]:.6g}"/>\n'
        "    </inertial>\n"
    )


def mesh_link(name, mesh_file, inertial_xml, material):
    uri = f"package://{PACKAGE}/meshes/collision/{mesh_file}"
    geo = f'<geometry><mesh filename="{uri}"/></geometry>'
    return (
        f'  <link name="{name}">\n{inertial_xml}'
        f'    <visual>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n      {geo}\n      <material name="{material}"/>\n    </visual>\n'
        f'    <collision>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n      {geo}\n    </collision>\n'
        "  </link>\n"
    )


def link_inertial(shapes, R, p, mass):
    """The inertial block panda_like.urdf uses for these shapes (same estimates)."""
    text = g.link_xml("x", shapes, R, p, mass)
    return text[text.index("    <inertial>"):text.index("    </inertial>\n") + len("    </inertial>\n")]


def build():
    origins = [g.dh_origin(a, alpha, d) for a, d, alpha in g.PANDA_DH]
    frames = g.zero_pose_frames(origins)
    shapes = g.panda_shapes()
    R7, p7 = frames[6]
    flange = g.add(p7, g.mat_vec(R7, [0, 0, g.PANDA_FLANGE_D]))
    hand_R = g.mat_mul(R7, g.rz(-math.pi / 4))
    meshes, links = {}, []
    ident = ([[1, 0, 0], [0, 1, 0], [0, 0, 1]], [0.0, 0.0, 0.0])
    link_frames = [ident] + frames[:7]
    for i in range(8):
        name = f"panda_link{i}"
        R, p = link_frames[i]
        meshes[f"link{i}.obj"] = Mesh().from_shapes(shapes[name]).to_link(R, p).obj(name)
        mass = g.PANDA_BASE_MASS if i == 0 else g.PANDA_MASS[i - 1]
        links.append(mesh_link(name, f"link{i}.obj", link_inertial(shapes[name], R, p, mass),
                               "white" if i % 2 == 0 else "grey"))
    links.append('  <link name="panda_link8"/>\n')
    # The hand, in its own frame (z along the flange axis, fingers along y).
    hx, hy, hz = HAND_BODY
    hand = Mesh()
    hand.box([0.0, 0.0, hz / 2], [hx, hy, hz])
    meshes["hand.obj"] = hand.obj("panda_hand")
    i_hand = [g.PANDA_HAND_MASS * (hy * hy + hz * hz) / 12, g.PANDA_HAND_MASS * (hx * hx + hz * hz) / 12,
              g.PANDA_HAND_MASS * (hx * hx + hy * hy) / 12]
    links.append(mesh_link("panda_hand", "hand.obj", inertial(g.PANDA_HAND_MASS, [0, 0, hz / 2], i_hand), "dark"))
    fx, fy, fz = FINGER_SIZE
    i_f = [FINGER_MASS * (fy * fy + fz * fz) / 12, FINGER_MASS * (fx * fx + fz * fz) / 12,
           FINGER_MASS * (fx * fx + fy * fy) / 12]
    for side, sign in (("left", 1.0), ("right", -1.0)):
        finger = Mesh()
        finger.box([0.0, sign * fy / 2, fz / 2], [fx, fy, fz], div=3)
        meshes[f"finger_{side}.obj"] = finger.obj(f"panda_{side}finger")
        links.append(mesh_link(f"panda_{side}finger", f"finger_{side}.obj",
                               inertial(FINGER_MASS, [0, sign * fy / 2, fz / 2], i_f), "dark"))
    joints = []
    names = [f"panda_link{i}" for i in range(9)]
    for i in range(7):
        xyz, rpy = origins[i]
        lim = (g.PANDA_Q_MIN[i], g.PANDA_Q_MAX[i], g.PANDA_DQ_MAX[i], g.PANDA_TAU_MAX[i])
        joints.append(g.joint_xml(f"panda_joint{i + 1}", "revolute", names[i], names[i + 1], xyz, rpy, limit=lim))
    joints.append(g.joint_xml("panda_joint8", "fixed", "panda_link7", "panda_link8", [0, 0, g.PANDA_FLANGE_D], [0, 0, 0]))
    joints.append(g.joint_xml("panda_hand_joint", "fixed", "panda_link8", "panda_hand", [0, 0, 0], [0, 0, -math.pi / 4]))
    joints.append(g.joint_xml("panda_finger_joint1", "prismatic", "panda_hand", "panda_leftfinger",
                              [0, 0, FINGER_Z], [0, 0, 0], axis=(0, 1, 0), limit=FINGER_RANGE))
    j2 = g.joint_xml("panda_finger_joint2", "prismatic", "panda_hand", "panda_rightfinger",
                     [0, 0, FINGER_Z], [0, 0, 0], axis=(0, -1, 0), limit=FINGER_RANGE)
    joints.append(j2.replace("  </joint>\n", '    <mimic joint="panda_finger_joint1"/>\n  </joint>\n'))
    urdf = '<?xml version="1.0"?>\n'
    urdf += "<!-- A Panda laid out as Franka's description package is (meshes by package://, fingers, no TCP link),\n"
    urdf += "     written for safehri by robots/gen_panda_mesh.py; sources in robots/README.md -->\n"
    urdf += '<robot name="panda">\n' + g.MATERIALS + "".join(links) + "".join(joints) + "</robot>\n"
    return urdf, meshes


PACKAGE_XML = f"""<?xml version="1.0"?>
<package format="2">
  <name>{PACKAGE}</name>
  <version>0.1.0</version>
  <description>A Panda description with mesh colliders, written for safehri's tests (robots/gen_panda_mesh.py).</description>
  <maintainer email="safehri@example.org">safehri</maintainer>
  <license>Apache-2.0</license>
</package>
"""


if __name__ == "__main__":
    urdf, meshes = build()
    os.makedirs(os.path.join(OUT, "urdf"), exist_ok=True)
    os.makedirs(os.path.join(OUT, "meshes", "collision"), exist_ok=True)
    with open(os.path.join(OUT, "package.xml"), "w") as f:
        f.write(PACKAGE_XML)
    with open(os.path.join(OUT, "urdf", "panda.urdf"), "w") as f:
        f.write(urdf)
    for name, text in meshes.items():
        with open(os.path.join(OUT, "meshes", "collision", name), "w") as f:
            f.write(text)
    print("wrote", OUT, "with", len(meshes), "meshes")
