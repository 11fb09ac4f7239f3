#!/usr/bin/env python3
"""Writes the Fetch-like arm description: fetch.urdf, fetch_roll100.urdf (the same arm with the upper-arm roll
limited to 100 N m), and meshes/*.stl (binary STL).

Python 3 standard library only. The outputs are committed, so the build never runs this; rerun it after
changing a number here:  python3 robots/fetch/generate.py

The arm: a fixed pedestal, 7 revolute joints with Fetch's kinematic layout (pan z, lift y, roll x, flex y,
roll x, flex y, roll x; the same link offsets), a palm and two prismatic fingers. Visual meshes are simple
cylinders and boxes; collision shapes are primitives, except a coarse 12-triangle palm hull (exercises the
mesh path of the physics plugins). Inertials are those of solid cylinders/boxes of the given mass.
"""
import math
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))
MESH_DIR = os.path.join(HERE, "meshes")


# ---------------------------------------------------------------------------------------------- meshes
def cylinder(axis, centre, radius, length, sides=16):
    """Triangles of a closed cylinder along axis 'x'|'y'|'z' centred at `centre`."""
    def place(a, b, h):  # a, b: the circle coordinates, h: along the axis
        if axis == "x":
            p = (h, a, b)
        elif axis == "y":
            p = (b, h, a)
        else:
            p = (a, b, h)
        return tuple(c + o for c, o in zip(p, centre))

    tris = []
    h0, h1 = -length / 2, length / 2
    for k in range(sides):
        t0, t1 = 2 * math.pi * k / sides, 2 * math.pi * (k + 1) / sides
        a0, b0 = radius * math.cos(t0), radius * math.sin(t0)
        a1, b1 = radius * math.cos(t1), radius * math.sin(t1)
        tris.append((place(a0, b0, h0), place(a1, b1, h1), place(a0, b0, h1)))
        tris.append((place(a0, b0, h0), place(a1, b1, h0), place(a1, b1, h1)))
        tris.append((place(0, 0, h1), place(a0, b0, h1), place(a1, b1, h1)))
        tris.append((place(0, 0, h0), place(a1, b1, h0), place(a0, b0, h0)))
    return tris


def box(centre, size):
    cx, cy, cz = centre
    hx, hy, hz = (s / 2 for s in size)
    v = [(cx + sx * hx, cy + sy * hy, cz + sz * hz) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    # v index = 4*ix + 2*iy + iz
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = []
    for a, b, c, d in faces:
        tris.append((v[a], v[b], v[c]))
        tris.append((v[a], v[c], v[d]))
    return tris


def write_stl(name, tris):
    os.makedirs(MESH_DIR, exist_ok=True)
    with open(os.path.join(MESH_DIR, name), "wb") as f:
        f.write(b"AACHER generated mesh".ljust(80, b" "))
        f.write(struct.pack("<I", len(tris)))
        for t in tris:
            f.write(struct.pack("<3f", 0.0, 0.0, 0.0))  # readers recompute normals
            for p in t:
                f.write(struct.pack("<3f", *p))
            f.write(struct.pack("<H", 0))


# ---------------------------------------------------------------------------------------------- inertia
def cyl_inertia(m, r, length, axis):
    along = 0.5 * m * r * r
    across = m * (3 * r * r + length * length) / 12
    return {"x": (along, across, across), "y": (across, along, across), "z": (across, across, along)}[axis]


def box_inertia(m, size):
    x, y, z = size
    return (m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12)


def fmt(v):
    return " ".join("%.6g" % c for c in v)


def inertial(mass, com, diag):
    return ('    <inertial><origin xyz="%s" rpy="0 0 0"/><mass value="%.6g"/>'
            '<inertia ixx="%.6g" ixy="0" ixz="0" iyy="%.6g" iyz="0" izz="%.6g"/></inertial>\n'
            % (fmt(com), mass, diag[0], diag[1], diag[2]))


RPY = {"x": "0 1.5707963 0", "y": "1.5707963 0 0", "z": "0 0 0"}  # URDF cylinders lie along local z


def col_cylinder(axis, centre, r, length):
    return ('    <collision><origin xyz="%s" rpy="%s"/><geometry><cylinder radius="%.6g" length="%.6g"/>'
            '</geometry></collision>\n' % (fmt(centre), RPY[axis], r, length))


def col_box(centre, size):
    return ('    <collision><origin xyz="%s"/><geometry><box size="%s"/></geometry></collision>\n'
            % (fmt(centre), fmt(size)))


def col_mesh(name):
    return ('    <collision><geometry><mesh filename="package://fetch/meshes/%s"/></geometry></collision>\n' % name)


def visual(name, colour):
    return ('    <visual><geometry><mesh filename="package://fetch/meshes/%s"/></geometry>'
            '<material name="%s"><color rgba="%s"/></material></visual>\n' % (name, colour[0], fmt(colour[1])))


GREY = ("grey", (0.6, 0.6, 0.62, 1))
BLUE = ("blue", (0.1, 0.3, 0.7, 1))
DARK = ("dark", (0.2, 0.2, 0.22, 1))

# Fetch's link offsets (x along the arm), metres; the upper arm and forearm are 3 cm longer than Fetch's so the
# gripper, pointing down, covers the whole goal region of the tasks without nearing the straight-arm singularity.
PAN_HEIGHT = 0.96          # shoulder pan axis above the floor (pedestal + torso)
LIFT = (0.117, 0, 0.06)    # pan -> lift
UPPER = 0.25               # lift -> upperarm roll (Fetch: 0.219)
ELBOW = 0.133              # upperarm roll -> elbow flex
FORE = 0.23                # elbow flex -> forearm roll (Fetch: 0.197)
WRIST = 0.1245             # forearm roll -> wrist flex
ROLL = 0.1385              # wrist flex -> wrist roll
GRIP = 0.16645             # wrist roll -> gripper_link (the finger centre)
GRIP_SITE = 0.01           # grip_site ahead of gripper_link along x (fingertips are 0.02 further)
FINGER = (0.06, 0.014, 0.025)  # finger pad box, x along the gripper, y the closing direction
FINGER_TRAVEL = 0.05       # each finger opens 0..0.05 m

# name, parent, origin, axis, limits: (lower, upper, effort, velocity) for a revolute joint or (effort,
# velocity) for a continuous roll joint, mass, visual/collision shape spec. The efforts let the gripper follow
# the action's full 1.25 m/s along each axis: the upper-arm roll carries most of a sideways (y) move, and at
# 100 N m it saturated and left the gripper swinging 3 cm past a fast stop.
ARM = [
    ("shoulder_pan", "base_link", (0, 0, PAN_HEIGHT), "z", (-1.6056, 1.6056, 400, 6.28), 2.5,
     [("cyl", "z", (0, 0, 0.03), 0.075, 0.06), ("cyl", "x", (0.06, 0, 0.06), 0.06, 0.12)]),
    ("shoulder_lift", "shoulder_pan_link", LIFT, "y", (-1.7, 1.518, 400, 6.28), 2.6,
     [("cyl", "y", (0, 0, 0), 0.065, 0.13), ("cyl", "x", (UPPER / 2, 0, 0), 0.055, UPPER)]),
    ("upperarm_roll", "shoulder_lift_link", (UPPER, 0, 0), "x", (200, 6.28), 2.3,
     [("cyl", "x", (ELBOW / 2, 0, 0), 0.055, ELBOW)]),
    ("elbow_flex", "upperarm_roll_link", (ELBOW, 0, 0), "y", (-2.251, 2.251, 250, 6.28), 2.1,
     [("cyl", "y", (0, 0, 0), 0.06, 0.12), ("cyl", "x", (FORE / 2, 0, 0), 0.05, FORE)]),
    ("forearm_roll", "elbow_flex_link", (FORE, 0, 0), "x", (100, 6.28), 1.6,
     [("cyl", "x", (WRIST / 2, 0, 0), 0.05, WRIST)]),
    ("wrist_flex", "forearm_roll_link", (WRIST, 0, 0), "y", (-2.16, 2.16, 100, 6.28), 1.2,
     [("cyl", "y", (0, 0, 0), 0.05, 0.1), ("cyl", "x", (ROLL / 2, 0, 0), 0.045, ROLL)]),
    ("wrist_roll", "wrist_flex_link", (ROLL, 0, 0), "x", (100, 6.28), 0.4,
     [("cyl", "x", (0.03, 0, 0), 0.045, 0.06)]),
]
PALM = ((-0.065, 0, 0), (0.09, 0.13, 0.06), 1.5)  # centre, size, mass


def main():
    links, joints = [], []
    # Pedestal: fixed to the world by the physics plugin; its mass does not move.
    base_tris = box((0, 0, 0.05), (0.3, 0.3, 0.1)) + cylinder("z", (0, 0, (0.1 + PAN_HEIGHT) / 2), 0.1,
                                                               PAN_HEIGHT - 0.1)
    write_stl("base_link.stl", base_tris)
    links.append('  <link name="base_link">\n' + inertial(40, (0, 0, 0.3), box_inertia(40, (0.3, 0.3, 0.6))) +
                 visual("base_link.stl", DARK) + col_box((0, 0, 0.05), (0.3, 0.3, 0.1)) +
                 col_cylinder("z", (0, 0, (0.1 + PAN_HEIGHT) / 2), 0.1, PAN_HEIGHT - 0.1) + "  </link>\n")

    for name, parent, origin, axis, limits, mass, shapes in ARM:
        tris, cols = [], ""
        for kind, ax, centre, r, length in shapes:
            tris += cylinder(ax, centre, r, length)
            cols += col_cylinder(ax, centre, r, length)
        write_stl(name + "_link.stl", tris)
        # Inertia of the main (last) cylinder, at its centre.
        _, ax, centre, r, length = shapes[-1]
        links.append('  <link name="%s_link">\n' % name + inertial(mass, centre, cyl_inertia(mass, r, length, ax)) +
                     visual(name + "_link.stl", BLUE if axis != "x" else GREY) + cols + "  </link>\n")
        axis_vec = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}[axis]
        if len(limits) == 4:
            kind, lim = "revolute", '<limit lower="%.6g" upper="%.6g" effort="%.6g" velocity="%.6g"/>' % limits
        else:
            kind, lim = "continuous", '<limit effort="%.6g" velocity="%.6g"/>' % limits
        joints.append('  <joint name="%s_joint" type="%s">\n    <parent link="%s"/><child link="%s_link"/>\n'
                      '    <origin xyz="%s" rpy="0 0 0"/><axis xyz="%s"/>%s<dynamics damping="0.5"/>\n'
                      '  </joint>\n' % (name, kind, parent, name, fmt(origin), axis_vec, lim))

    # Palm: a box-shaped visual, and a coarse convex hull (a slightly tapered box) for collision.
    centre, size, mass = PALM
    write_stl("gripper_link.stl", box(centre, size) + cylinder("x", (-0.12, 0, 0), 0.045, 0.02))
    cx, cy, cz = centre
    hx, hy, hz = (s / 2 for s in size)
    hull = [(cx + sx * hx, cy + sy * hy * (0.9 if sx < 0 else 1.0), cz + sz * hz)
            for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    write_stl("gripper_collision.stl", [t for a, b, c, d in faces for t in ((hull[a], hull[b], hull[c]),
                                                                               (hull[a], hull[c], hull[d]))])
    links.append('  <link name="gripper_link">\n' + inertial(mass, centre, box_inertia(mass, size)) +
                 visual("gripper_link.stl", GREY) + col_mesh("gripper_collision.stl") + "  </link>\n")
    joints.append('  <joint name="gripper_joint" type="fixed">\n    <parent link="wrist_roll_link"/>'
                  '<child link="gripper_link"/>\n    <origin xyz="%.6g 0 0" rpy="0 0 0"/>\n  </joint>\n' % GRIP)

    # Fingers: at joint position 0 their inner faces meet at y = 0 (closed); they open along +-y.
    for side, sign in (("l", 1), ("r", -1)):
        c = (0, sign * FINGER[1] / 2, 0)
        write_stl("%s_gripper_finger_link.stl" % side, box(c, FINGER))
        links.append('  <link name="%s_gripper_finger_link">\n' % side +
                     inertial(0.1, c, box_inertia(0.1, FINGER)) +
                     visual("%s_gripper_finger_link.stl" % side, DARK) + col_box(c, FINGER) + "  </link>\n")
        joints.append('  <joint name="%s_gripper_finger_joint" type="prismatic">\n    <parent link="gripper_link"/>'
                      '<child link="%s_gripper_finger_link"/>\n    <origin xyz="0 0 0" rpy="0 0 0"/>'
                      '<axis xyz="0 %d 0"/><limit lower="0" upper="%.6g" effort="200" velocity="0.5"/>'
                      '<dynamics damping="1"/>\n  </joint>\n' % (side, side, sign, FINGER_TRAVEL))

    # The grip site: the point between the fingers that the tasks control and observe (no mass, no shape).
    links.append('  <link name="grip_site"/>\n')
    joints.append('  <joint name="grip_site_joint" type="fixed">\n    <parent link="gripper_link"/>'
                  '<child link="grip_site"/>\n    <origin xyz="%.6g 0 0" rpy="0 0 0"/>\n  </joint>\n' % GRIP_SITE)

    urdf = ('<?xml version="1.0"?>\n<!-- Generated by generate.py (AACHER): a Fetch-like 7-DOF arm with a '
            'two-finger parallel gripper. Edit the script, not this file. -->\n<robot name="fetch_arm">\n' +
            "".join(links) + "".join(joints) + "</robot>\n")
    with open(os.path.join(HERE, "fetch.urdf"), "w") as f:
        f.write(urdf)
    # The same arm with the upper-arm roll limited to 100 N m: the Fetch runs of docs/results.md made with that
    # limit used it, and the sweeps that compare other runs with them name it.
    roll = '<limit effort="200" velocity="6.28"/>'
    assert urdf.count(roll) == 1
    with open(os.path.join(HERE, "fetch_roll100.urdf"), "w") as f:
        f.write(urdf.replace(roll, '<limit effort="100" velocity="6.28"/>').replace(
            "Edit the script, not this file.", "The upper-arm roll at 100 N m."))


if __name__ == "__main__":
    main()
