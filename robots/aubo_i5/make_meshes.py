#!/usr/bin/env python3
"""Writes the AUBO-i5 meshes (Wavefront OBJ) next to aubo_i5.urdf: coarse capsules for collision, finer
capsules plus joint-housing cylinders for the visuals. Python 3 standard library only.

The shapes are coarse stand-ins sized from the public dimensions (link lengths 0.408 / 0.376 m, offsets
0.1215 / 0.1025 / 0.094 m), not AUBO's CAD. Each collision capsule is its own file, named by one <collision>
element of aubo_i5.urdf, so a physics plugin can fit one capsule per element (simbody_aubo does). A new
capsule here needs a new <collision> element there.

Run from anywhere:  python3 robots/aubo_i5/make_meshes.py   (the generated files are committed)
"""
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))

# Collision capsules per link, in the link frame: (p0, p1, radius), metres.
COLLISION = {
    "base_link": [((0, 0, 0.03), (0, 0, 0.05), 0.07)],
    "shoulder_Link": [((0, 0, -0.02), (0, 0, 0.0), 0.065),      # vertical housing around the yaw axis
                      ((0, 0.03, 0), (0, 0.125, 0), 0.065)],    # shoulder-lift motor, along y
    "upperArm_Link": [((0, 0, 0), (0.408, 0, 0), 0.06)],
    "foreArm_Link": [((0, 0, 0), (0.376, 0, 0), 0.05)],
    "wrist1_Link": [((0, 0, 0), (0, 0.05, 0), 0.045)],
    "wrist2_Link": [((0, 0, 0), (0, -0.05, 0), 0.045)],
    "wrist3_Link": [((0, 0, -0.04), (0, 0, -0.03), 0.035)],    # flange disc behind the tool face z = 0
}

# Visual parts: ("capsule", p0, p1, r) or ("cylinder", p0, p1, r).
VISUAL = {
    "base_link": [("cylinder", (0, 0, 0), (0, 0, 0.11), 0.08)],
    "shoulder_Link": [("cylinder", (0, 0, -0.012), (0, 0, 0.06), 0.065),
                      ("cylinder", (0, 0.0, 0), (0, 0.16, 0), 0.062)],
    "upperArm_Link": [("cylinder", (0, 0, -0.06), (0, 0, 0.06), 0.065),
                      ("capsule", (0.02, 0, 0), (0.39, 0, 0), 0.05),
                      ("cylinder", (0.408, 0, -0.055), (0.408, 0, 0.055), 0.055)],
    "foreArm_Link": [("capsule", (0.02, 0, 0), (0.36, 0, 0), 0.04),
                     ("cylinder", (0.376, 0, -0.045), (0.376, 0, 0.045), 0.045)],
    "wrist1_Link": [("cylinder", (0, 0, -0.04), (0, 0, 0.04), 0.045),
                    ("cylinder", (0, 0.0, 0), (0, 0.06, 0), 0.043)],
    "wrist2_Link": [("cylinder", (0, 0, -0.045), (0, 0, 0.04), 0.043),
                    ("cylinder", (0, 0.0, 0), (0, -0.055, 0), 0.042)],
    "wrist3_Link": [("cylinder", (0, 0, -0.045), (0, 0, 0.0), 0.035)],
}


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def unit(a):
    n = math.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
    return scale(a, 1.0 / n)


def frame(p0, p1):
    """Unit axis from p0 to p1 and two unit vectors perpendicular to it (right-handed u, v, axis)."""
    axis = unit(sub(p1, p0)) if p0 != p1 else (0.0, 0.0, 1.0)
    helper = (1.0, 0.0, 0.0) if abs(axis[0]) < 0.9 else (0.0, 1.0, 0.0)
    u = unit(cross(helper, axis))
    v = cross(axis, u)
    return axis, u, v


def capsule(p0, p1, r, around, rings):
    """Vertices and CCW triangles of a capsule: two hemispheres of `rings` latitude bands joined by a tube."""
    axis, u, v = frame(p0, p1)
    verts = [add(p0, scale(axis, -r))]  # south pole
    # latitude angles from the south pole (-pi/2) to the equator, then equator to the north pole
    lats = [(-math.pi / 2 + math.pi / 2 * k / rings, p0) for k in range(1, rings + 1)]
    lats += [(math.pi / 2 * k / rings, p1) for k in range(0, rings)]
    for lat, centre in lats:
        for i in range(around):
            a = 2 * math.pi * i / around
            radial = add(scale(u, math.cos(a)), scale(v, math.sin(a)))
            verts.append(add(centre, add(scale(radial, r * math.cos(lat)), scale(axis, r * math.sin(lat)))))
    verts.append(add(p1, scale(axis, r)))  # north pole
    return verts, band_triangles(len(lats), around)


def cylinder(p0, p1, r, around):
    axis, u, v = frame(p0, p1)
    verts = [p0]
    for centre in (p0, p1):
        for i in range(around):
            a = 2 * math.pi * i / around
            verts.append(add(centre, scale(add(scale(u, math.cos(a)), scale(v, math.sin(a))), r)))
    verts.append(p1)
    return verts, band_triangles(2, around)


def band_triangles(nrings, around):
    """Triangles for: vertex 0 (bottom pole), nrings rings of `around` vertices, last vertex (top pole).
    Rings run counter-clockwise seen from the top, so these faces point outwards."""
    tris = []
    top = 1 + nrings * around
    for i in range(around):
        tris.append((0, 1 + (i + 1) % around, 1 + i))
    for k in range(nrings - 1):
        a0, b0 = 1 + k * around, 1 + (k + 1) * around
        for i in range(around):
            j = (i + 1) % around
            tris.append((a0 + i, a0 + j, b0 + j))
            tris.append((a0 + i, b0 + j, b0 + i))
    last = 1 + (nrings - 1) * around
    for i in range(around):
        tris.append((last + i, last + (i + 1) % around, top))
    return tris


def write_obj(path, parts, comment):
    lines = ["# " + comment, "# generated by make_meshes.py; do not edit by hand"]
    base = 1
    faces = []
    for verts, tris in parts:
        lines += ["v %.6f %.6f %.6f" % p for p in verts]
        faces += ["f %d %d %d" % (a + base, b + base, c + base) for a, b, c in tris]
        base += len(verts)
    with open(path, "w") as f:
        f.write("\n".join(lines + faces) + "\n")


def main():
    for d in ("visual", "collision"):
        os.makedirs(os.path.join(HERE, "meshes", d), exist_ok=True)
    for link, caps in COLLISION.items():
        for k, (p0, p1, r) in enumerate(caps):
            path = os.path.join(HERE, "meshes", "collision", "%s_%d.obj" % (link, k))
            write_obj(path, [capsule(p0, p1, r, 8, 2)], "%s collision capsule %d, r = %g m" % (link, k, r))
    for link, shapes in VISUAL.items():
        parts = []
        for kind, p0, p1, r in shapes:
            parts.append(capsule(p0, p1, r, 24, 6) if kind == "capsule" else cylinder(p0, p1, r, 32))
        write_obj(os.path.join(HERE, "meshes", "visual", link + ".obj"), parts, link + " visual")


if __name__ == "__main__":
    main()
