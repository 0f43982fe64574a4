#!/usr/bin/env python3
"""Plants strand shapes the codec never saw on the roots of a generated head, for
`strandhead fit` (docs/CODEC.md, "Outside check").

    python3 bench/codec_outside_check.py HEAD_DIR/hair_guides.data OUT.data SET [SEED]

HEAD_DIR is a folder written by `strandhead hair PROMPT -o HEAD_DIR`. Each output strand
starts at a guide's root, leaves along the guide's first segment and falls under world
gravity (-y), with a shape drawn per strand from SET, whose parameters lie outside the
ranges of the codec's training families (crates/codec/src/families.rs):

  coil-tight   helices of radius 0.9-1.4 mm, pitch 2-3 mm (training: >= 1.5 mm)
  coil-mid     helices of radius 12-18 mm, pitch 4-9 cm, tapering 2x (between families)
  coil-wide    helices of radius 5-7 cm, pitch 15-25 cm (training: <= 5 cm, <= 15 cm)
  wave-long    two superposed planar waves, wavelengths 13-25 cm and 2-4 cm
  fall         straight strands falling hard (world gravity), 0.6-1.1 m

This generator is written independently of the training one: world-frame gravity instead
of a root-frame direction, a different droop law, different parameter ranges. Strands keep
at least 8 of their 100 points per turn (shorter strands for tighter coils), as the
training corpus does. Seeded; standard library + numpy only.
"""
import struct
import sys

import numpy as np


def read_data(path):
    b = open(path, "rb").read()
    (count,) = struct.unpack_from("<i", b, 0)
    at, out = 4, []
    for _ in range(count):
        (n,) = struct.unpack_from("<i", b, at)
        at += 4
        out.append(np.frombuffer(b, dtype="<f4", count=3 * n, offset=at).reshape(n, 3).astype(np.float64))
        at += 12 * n
    return out


def write_data(path, strands):
    parts = [struct.pack("<i", len(strands))]
    for s in strands:
        parts.append(struct.pack("<i", len(s)))
        parts.append(np.asarray(s, dtype="<f4").tobytes())
    open(path, "wb").write(b"".join(parts))


def centreline(root, d0, length, droop, steps):
    """Points and unit directions of a centreline that turns towards -y at rate `droop`."""
    ds = length / steps
    g = np.array([0.0, -1.0, 0.0])
    p, d = root.copy(), d0 / np.linalg.norm(d0)
    pts, dirs = [p.copy()], [d.copy()]
    for _ in range(steps):
        d = d + (g - d * d.dot(g)) * droop * ds
        d /= np.linalg.norm(d)
        p = p + d * ds
        pts.append(p.copy())
        dirs.append(d.copy())
    return np.array(pts), np.array(dirs)


def frame_along(dirs):
    """A rotation-minimising normal along the directions."""
    u = np.cross(dirs[0], [0.3, 0.9, 0.1])
    u /= np.linalg.norm(u)
    us = []
    for d in dirs:
        u = u - d * d.dot(u)
        u /= np.linalg.norm(u)
        us.append(u.copy())
    us = np.array(us)
    return us, np.cross(dirs, us)


def resample(pts, n=100):
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, pts[:, k]) for k in range(3)], axis=1)


def cut(pts, length):
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    k = int(np.searchsorted(s, length))
    if k >= len(s):
        return pts
    t = (length - s[k - 1]) / max(seg[k - 1], 1e-12)
    return np.vstack([pts[:k], pts[k - 1] + t * (pts[k] - pts[k - 1])])


def planted(rng, root, d0, kind):
    steps = 4000
    if kind == "fall":
        length = rng.uniform(0.6, 1.1)
        pts, _ = centreline(root, d0, length, rng.uniform(25.0, 60.0), steps)
        return resample(pts)
    if kind.startswith("coil"):
        r, pitch, taper = {
            "coil-tight": (rng.uniform(0.0009, 0.0014), rng.uniform(0.002, 0.003), 1.0),
            "coil-mid": (rng.uniform(0.012, 0.018), rng.uniform(0.04, 0.09), 2.0),
            "coil-wide": (rng.uniform(0.05, 0.07), rng.uniform(0.15, 0.25), 1.0),
        }[kind]
        turn = np.hypot(pitch, 2 * np.pi * r * max(taper, 1.0))
        length = min(rng.uniform(0.05, 0.8), turn * 99 / 8)
        centre_len = length * pitch / turn * 1.3 + 0.02
        pts, dirs = centreline(root, d0, centre_len, rng.uniform(3.0, 20.0), steps)
        u, v = frame_along(dirs)
        s = np.linspace(0.0, centre_len, steps + 1)
        ramp = 1.0 - np.exp(-s / rng.uniform(0.005, 0.03))
        rad = r * ramp * (1.0 + (taper - 1.0) * s / centre_len)
        ph = rng.uniform(0, 2 * np.pi)
        hand = rng.choice([-1.0, 1.0])
        th = 2 * np.pi * s / pitch + ph
        off = (u * (np.cos(th) - np.cos(ph))[:, None] + hand * v * (np.sin(th) - np.sin(ph))[:, None]) * rad[:, None]
        return resample(cut(pts + off, length))
    if kind == "wave-long":
        length = rng.uniform(0.3, 0.8)
        pts, dirs = centreline(root, d0, length, rng.uniform(3.0, 15.0), steps)
        u, v = frame_along(dirs)
        s = np.linspace(0.0, length, steps + 1)
        ramp = 1.0 - np.exp(-s / rng.uniform(0.01, 0.05))
        l1, l2 = rng.uniform(0.13, 0.25), max(rng.uniform(0.02, 0.04), length * 8 / 99)
        a1, a2 = rng.uniform(0.01, 0.03), rng.uniform(0.002, 0.006)
        p1, p2 = rng.uniform(0, 2 * np.pi, 2)
        w = a1 * (np.sin(2 * np.pi * s / l1 + p1) - np.sin(p1)) + a2 * (np.sin(2 * np.pi * s / l2 + p2) - np.sin(p2))
        return resample(cut(pts + u * (ramp * w)[:, None], length))
    raise SystemExit(f"unknown set {kind!r}: coil-tight, coil-mid, coil-wide, wave-long or fall")


def main():
    if len(sys.argv) < 4:
        raise SystemExit(__doc__)
    guides = read_data(sys.argv[1])
    kind = sys.argv[3]
    rng = np.random.default_rng(int(sys.argv[4]) if len(sys.argv) > 4 else 1)
    out = []
    for g in guides:
        if len(g) < 2:
            continue
        out.append(planted(rng, g[0], g[1] - g[0], kind))
    write_data(sys.argv[2], out)
    print(f"{len(out)} {kind} strands -> {sys.argv[2]}")


if __name__ == "__main__":
    main()
