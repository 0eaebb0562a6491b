"""Tessellation of UsdGeom's implicit gprims (Sphere, Cube, Cylinder, Cone, Capsule, Plane).

Each function returns `(points, triangles)`: float32 (n, 3) and uint32 (m, 3) numpy arrays in the
prim's local space, counter-clockwise seen from outside, following each schema's definition (its
`axis`, and fallbacks for unauthored attributes).
"""

import numpy as np

SEGMENTS = 32  # around the axis
RINGS = 16     # pole to pole


def _axis_frame(axis):
    """Columns mapping a Z-axis shape onto the authored `axis` (keeps right-handedness)."""
    axis = str(axis or "Z")
    if axis == "X":
        return np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], dtype=np.float64)
    if axis == "Y":
        return np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], dtype=np.float64)
    return np.eye(3)


def _revolve(profile):
    """Surface of revolution about Z of `profile`: a list of (r, z) from bottom to top.

    Rings of radius 0 collapse to a single pole vertex.
    """
    pts, rows = [], []
    angles = np.linspace(0.0, 2.0 * np.pi, SEGMENTS, endpoint=False)
    for r, z in profile:
        if r == 0.0:
            rows.append([len(pts)] * SEGMENTS)
            pts.append((0.0, 0.0, z))
        else:
            start = len(pts)
            pts.extend((r * np.cos(a), r * np.sin(a), z) for a in angles)
            rows.append(list(range(start, start + SEGMENTS)))
    tris = []
    for lo, hi in zip(rows[:-1], rows[1:]):
        for j in range(SEGMENTS):
            k = (j + 1) % SEGMENTS
            a, b, c, d = lo[j], lo[k], hi[k], hi[j]
            if a != b:
                tris.append((a, b, c))
            if c != d:
                tris.append((a, c, d))
    return np.array(pts, dtype=np.float64), np.array(tris, dtype=np.int64)


def sphere(radius):
    phis = np.linspace(-np.pi / 2, np.pi / 2, RINGS + 1)
    profile = [(0.0 if i in (0, RINGS) else radius * np.cos(p), radius * np.sin(p))
               for i, p in enumerate(phis)]
    return _revolve(profile)


def capsule(radius, height, axis):
    half = height / 2.0
    profile = []
    for i in range(RINGS // 2 + 1):
        p = -np.pi / 2 + (np.pi / 2) * i / (RINGS // 2)
        profile.append((0.0 if i == 0 else radius * np.cos(p), -half + radius * np.sin(p)))
    for i in range(RINGS // 2 + 1):
        p = (np.pi / 2) * i / (RINGS // 2)
        profile.append((0.0 if i == RINGS // 2 else radius * np.cos(p), half + radius * np.sin(p)))
    pts, tris = _revolve(profile)
    return pts @ _axis_frame(axis).T, tris


def cylinder(radius_bottom, radius_top, height, axis):
    half = height / 2.0
    profile = [(0.0, -half), (radius_bottom, -half), (radius_top, half), (0.0, half)]
    pts, tris = _revolve(profile)
    return pts @ _axis_frame(axis).T, tris


def cube(size):
    h = size / 2.0
    pts = np.array([[x, y, z] for x in (-h, h) for y in (-h, h) for z in (-h, h)])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = []
    for a, b, c, d in quads:
        tris += [(a, b, c), (a, c, d)]
    return pts, np.array(tris)


def plane(width, length, axis):
    w, l = width / 2.0, length / 2.0
    # A plane whose normal is `axis`.
    pts = np.array([[-w, -l, 0], [w, -l, 0], [w, l, 0], [-w, l, 0]], dtype=np.float64)
    return pts @ _axis_frame(axis).T, np.array([(0, 1, 2), (0, 2, 3)])


def tessellate(type_name, params):
    def p(name, default):
        v = params.get(name)
        return float(default if v is None else v)

    axis = params.get("axis") or "Z"
    if type_name == "Sphere":
        pts, tris = sphere(p("radius", 1.0))
    elif type_name == "Cube":
        pts, tris = cube(p("size", 2.0))
    elif type_name == "Cylinder":
        r = p("radius", 1.0)
        pts, tris = cylinder(r, r, p("height", 2.0), axis)
    elif type_name == "Cylinder_1":
        pts, tris = cylinder(p("radiusBottom", 1.0), p("radiusTop", 1.0), p("height", 2.0), axis)
    elif type_name == "Cone":
        pts, tris = cylinder(p("radius", 1.0), 0.0, p("height", 2.0), axis)
    elif type_name in ("Capsule", "Capsule_1"):
        pts, tris = capsule(p("radius", 0.5), p("height", 1.0), axis)
    elif type_name == "Plane":
        pts, tris = plane(p("width", 2.0), p("length", 2.0), axis)
    else:
        raise ValueError(type_name)
    return pts.astype("<f4"), tris.astype("<u4")
