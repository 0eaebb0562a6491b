"""Tessellation of UsdGeom's implicit gprims (Sphere, Cube, Cylinder, Cone, Capsule, Plane).

Each function returns `(points, triangles)`: float32 (n, 3) and uint32 (m, 3) numpy arrays in the
prim's local space, counter-clockwise seen from outside, following each schema's definition (its
`axis`, and fallbacks for unauthored attributes).
"""

import numpy as np

# Fine enough for the camera: the chord of a facet departs from the true surface by
# r·(1 − cos(π/SEGMENTS)) ≈ 5e-4 r, under a third of a pixel on a sphere 1000 pixels across;
# shading uses the true surface's normals.
SEGMENTS = 96  # around the axis
RINGS = 48     # pole to pole


def _axis_frame(axis):
    """Columns mapping a Z-axis shape onto the authored `axis` (keeps right-handedness)."""
    axis = str(axis or "Z")
    if axis == "X":
        return np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], dtype=np.float64)
    if axis == "Y":
        return np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], dtype=np.float64)
    return np.eye(3)


def _revolve(strips):
    """Surface of revolution about Z of `strips`: each a list of (r, z, nr, nz) from bottom to
    top, the profile point and the surface's normal there in the (r, z) plane. Consecutive
    rows of one strip are joined; separate strips meet at a crease (a cylinder's rim), with
    their own vertices so each side keeps its normal. Rings of radius 0 collapse to a single
    pole vertex.
    """
    pts, nrm, tris = [], [], []
    angles = np.linspace(0.0, 2.0 * np.pi, SEGMENTS, endpoint=False)
    for strip in strips:
        rows = []
        for r, z, nr, nz in strip:
            if r == 0.0:
                rows.append([len(pts)] * SEGMENTS)
                pts.append((0.0, 0.0, z))
                nrm.append((0.0, 0.0, 1.0 if nz >= 0 else -1.0) if nr == 0.0 else (nr, 0.0, nz))
            else:
                start = len(pts)
                pts.extend((r * np.cos(a), r * np.sin(a), z) for a in angles)
                nrm.extend((nr * np.cos(a), nr * np.sin(a), nz) for a in angles)
                rows.append(list(range(start, start + SEGMENTS)))
        for lo, hi in zip(rows[:-1], rows[1:]):
            for j in range(SEGMENTS):
                k = (j + 1) % SEGMENTS
                a, b, c, d = lo[j], lo[k], hi[k], hi[j]
                if a != b:
                    tris.append((a, b, c))
                if c != d:
                    tris.append((a, c, d))
    n = np.array(nrm, dtype=np.float64)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
    return np.array(pts, dtype=np.float64), np.array(tris, dtype=np.int64), n


def sphere(radius):
    phis = np.linspace(-np.pi / 2, np.pi / 2, RINGS + 1)
    strip = [(0.0 if i in (0, RINGS) else radius * np.cos(p), radius * np.sin(p),
              np.cos(p), np.sin(p)) for i, p in enumerate(phis)]
    return _revolve([strip])


def capsule(radius, height, axis):
    half = height / 2.0
    strip = []
    for i in range(RINGS // 2 + 1):
        p = -np.pi / 2 + (np.pi / 2) * i / (RINGS // 2)
        strip.append((0.0 if i == 0 else radius * np.cos(p), -half + radius * np.sin(p),
                      np.cos(p), np.sin(p)))
    for i in range(RINGS // 2 + 1):
        p = (np.pi / 2) * i / (RINGS // 2)
        strip.append((0.0 if i == RINGS // 2 else radius * np.cos(p), half + radius * np.sin(p),
                      np.cos(p), np.sin(p)))
    pts, tris, n = _revolve([strip])
    f = _axis_frame(axis)
    return pts @ f.T, tris, n @ f.T


def cylinder(radius_bottom, radius_top, height, axis):
    half = height / 2.0
    # The side's normal in the (r, z) plane: perpendicular to the slanted profile.
    side = np.array([height, radius_bottom - radius_top], dtype=np.float64)
    side /= max(np.linalg.norm(side), 1e-30)
    strips = [
        [(0.0, -half, 0.0, -1.0), (radius_bottom, -half, 0.0, -1.0)],
        [(radius_bottom, -half, side[0], side[1]), (radius_top, half, side[0], side[1])],
        [(radius_top, half, 0.0, 1.0), (0.0, half, 0.0, 1.0)],
    ]
    pts, tris, n = _revolve(strips)
    f = _axis_frame(axis)
    return pts @ f.T, tris, n @ f.T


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
    """`(points, triangles, normals)` of an implicit gprim: normals per point for the curved
    ones (the true surface's, so they shade smooth), `None` for the flat cube and plane."""
    def p(name, default):
        v = params.get(name)
        return float(default if v is None else v)

    axis = params.get("axis") or "Z"
    normals = None
    if type_name == "Sphere":
        pts, tris, normals = sphere(p("radius", 1.0))
    elif type_name == "Cube":
        pts, tris = cube(p("size", 2.0))
    elif type_name == "Cylinder":
        r = p("radius", 1.0)
        pts, tris, normals = cylinder(r, r, p("height", 2.0), axis)
    elif type_name == "Cylinder_1":
        pts, tris, normals = cylinder(p("radiusBottom", 1.0), p("radiusTop", 1.0),
                                      p("height", 2.0), axis)
    elif type_name == "Cone":
        pts, tris, normals = cylinder(p("radius", 1.0), 0.0, p("height", 2.0), axis)
    elif type_name in ("Capsule", "Capsule_1"):
        pts, tris, normals = capsule(p("radius", 0.5), p("height", 1.0), axis)
    elif type_name == "Plane":
        pts, tris = plane(p("width", 2.0), p("length", 2.0), axis)
    else:
        raise ValueError(type_name)
    if normals is not None:
        normals = normals.astype("<f4")
    return pts.astype("<f4"), tris.astype("<u4"), normals
