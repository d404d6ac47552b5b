"""3-vectors and quaternions (w, x, y, z) as Python lists of floats, for hot loops.

A numpy call costs about a microsecond on a 3-vector; these plain-float helpers are
several times faster and are what the 500 Hz controllers use. ``quaternion.py`` holds
the numpy versions for everything else; both follow the same conventions.
"""


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def conj(q):
    return [q[0], -q[1], -q[2], -q[3]]


def qmul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return [w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2]


def rotate(q, v):
    """R(q) v for a unit quaternion q: v + 2 w (e x v) + 2 e x (e x v)."""
    e = q[1:]
    t = cross(e, v)
    t = [2.0 * x for x in t]
    u = cross(e, t)
    return [v[i] + q[0] * t[i] + u[i] for i in range(3)]
