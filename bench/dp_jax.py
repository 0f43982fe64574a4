#!/usr/bin/env python3
"""JAX reference of strandhead's differentiable prismatization (DP), for the speed comparison
in docs/PERFORMANCE.md.

The same construction as crates/geom/src/prism.rs (DESIGN.md, "Facts from the authors'
implementation"): d_j = p_{j+1} - p_j (last copies previous), n = normalize((p - c) x d),
rotate n about d/|d| by theta_e = 2 pi e / K + pi/2 + pi/K (Rodrigues), vertex = p + w rot(n);
root and tip cap vertices; area-weighted vertex normals over the same faces. Forward returns
vertices and normals (also timed without normals); backward is jax.vjp of the vertices
with respect to (points, radius).

The strands are a seeded hair-like groom built the same way as `strandhead bench prism`'s
(the same recipe, not the same random numbers; the timing does not depend on the exact
shapes). Run on the CPU:

    JAX_PLATFORMS=cpu python3 bench/dp_jax.py [--strands 3000 --points 100 --sides 4 --runs 31]

Prints one JSON line like `strandhead bench prism`.
"""

import argparse
import json
import statistics
import time

import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_platforms", "cpu")


def synthetic_groom(strands, points, seed):
    """Hair-like strands: roots on a 10 cm sphere about (0, 1.7, 0), growing out then falling."""
    rng = np.random.default_rng(seed)
    theta = rng.uniform(0, 2 * np.pi, strands)
    polar = rng.uniform(0, 1.3, strands)
    d = np.stack([np.sin(polar) * np.cos(theta), np.cos(polar), np.sin(polar) * np.sin(theta)], -1)
    p = np.array([0.0, 1.7, 0.0]) + 0.1 * d
    step = 0.25 / (points - 1)
    out = np.empty((strands, points, 3), np.float32)
    out[:, 0] = p
    for j in range(1, points):
        d = d + np.array([0.0, -0.15, 0.0]) + 0.1 * rng.uniform(-1, 1, (strands, 3))
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        p = p + d * step
        out[:, j] = p
    return out


def make_kernel(points, sides):
    k = sides
    theta = 2 * np.pi * np.arange(k) / k + np.pi / 2 + np.pi / k
    cos_t = jnp.asarray(np.cos(theta), jnp.float32)
    sin_t = jnp.asarray(np.sin(theta), jnp.float32)

    def normalize(v):
        return v / jnp.linalg.norm(v, axis=-1, keepdims=True)

    def vertices(pts, w, center):
        # pts: (S, P, 3); w: (S,) radius per strand.
        d = pts[:, 1:] - pts[:, :-1]
        d = jnp.concatenate([d, d[:, -1:]], axis=1)
        u = normalize(d)
        n = normalize(jnp.cross(pts - center, d))
        # Rodrigues about u; u.n = 0 analytically but the full formula is kept, as in the
        # reference implementation.
        un = jnp.sum(u * n, -1, keepdims=True)[..., None, :]
        uxn = jnp.cross(u, n)
        c = cos_t[None, None, :, None]
        s = sin_t[None, None, :, None]
        rot = n[:, :, None] * c + uxn[:, :, None] * s + u[:, :, None] * un * (1 - c)
        ring = pts[:, :, None] + w[:, None, None, None] * rot  # (S, P, K, 3)
        side = ring.reshape(ring.shape[0], points * k, 3)
        return jnp.concatenate([side, pts[:, :1], pts[:, -1:]], axis=1), ring

    def normals(ring, pts):
        # Area-weighted vertex normals on the structured grid (no scatter): quad (j, e) has
        # A = v[j,e], B = v[j,e+1], C = v[j+1,e], D = v[j+1,e+1].
        a = ring[:, :-1]
        b = jnp.roll(ring, -1, axis=2)[:, :-1]
        c = ring[:, 1:]
        dd = jnp.roll(ring, -1, axis=2)[:, 1:]
        t1 = jnp.cross(b - a, c - a)
        t2 = jnp.cross(dd - b, c - b)
        zero = jnp.zeros_like(t1[:, :1])
        t1p = jnp.concatenate([zero, t1, zero], axis=1)  # index j+1 holds quad j
        t2p = jnp.concatenate([zero, t2, zero], axis=1)
        t1m = jnp.roll(t1p, 1, axis=2)
        t2m = jnp.roll(t2p, 1, axis=2)
        acc = t1p[:, 1:] + t1m[:, 1:] + t2m[:, 1:] + t1p[:, :-1] + t2p[:, :-1] + t2m[:, :-1]
        c0, c1 = pts[:, 0][:, None], pts[:, -1][:, None]
        r0, r1 = ring[:, 0], ring[:, -1]
        f0 = jnp.cross(jnp.roll(r0, -1, axis=1) - c0, r0 - c0)  # (C0, v[0,e+1], v[0,e])
        f1 = jnp.cross(r1 - c1, jnp.roll(r1, -1, axis=1) - c1)  # (C1, v[l,e], v[l,e+1])
        acc = acc.at[:, 0].add(f0 + jnp.roll(f0, 1, axis=1))
        acc = acc.at[:, -1].add(f1 + jnp.roll(f1, 1, axis=1))
        side = acc.reshape(acc.shape[0], points * k, 3)
        caps = jnp.stack([f0.sum(1), f1.sum(1)], axis=1)
        nrm = jnp.concatenate([side, caps], axis=1)
        return nrm / jnp.maximum(jnp.linalg.norm(nrm, axis=-1, keepdims=True), 1e-30)

    @jax.jit
    def forward(pts, w, center):
        v, ring = vertices(pts, w, center)
        return v, normals(ring, pts)

    @jax.jit
    def forward_vertices(pts, w, center):
        return vertices(pts, w, center)[0]

    @jax.jit
    def backward(pts, w, center, g):
        _, vjp = jax.vjp(lambda p, r: vertices(p, r, center)[0], pts, w)
        return vjp(g)

    return forward, forward_vertices, backward


def median_ms(f, runs):
    jax.block_until_ready(f())  # compile and warm up
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        jax.block_until_ready(f())
        times.append((time.perf_counter() - t) * 1e3)
    return statistics.median(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--strands", type=int, default=3000)
    ap.add_argument("--points", type=int, default=100)
    ap.add_argument("--sides", type=int, default=4)
    ap.add_argument("--runs", type=int, default=31)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    if a.strands < 1 or a.points < 2 or a.sides < 3 or a.runs < 1:
        ap.error("need --strands >= 1, --points >= 2, --sides >= 3, --runs >= 1")
    pts = jnp.asarray(synthetic_groom(a.strands, a.points, a.seed))
    w = jnp.full((a.strands,), 0.001, jnp.float32)
    center = jnp.asarray([0.0, 1.7, 0.0], jnp.float32)
    forward, forward_vertices, backward = make_kernel(a.points, a.sides)
    v, nrm = forward(pts, w, center)
    assert v.shape == (a.strands, a.points * a.sides + 2, 3)
    assert bool(jnp.all(jnp.isfinite(nrm)))
    g = jnp.asarray(np.random.default_rng(0).uniform(-1, 1, v.shape), jnp.float32)
    fwd = median_ms(lambda: forward(pts, w, center), a.runs)
    fwd_v = median_ms(lambda: forward_vertices(pts, w, center), a.runs)
    bwd = median_ms(lambda: backward(pts, w, center, g), a.runs)
    print(json.dumps({
        "impl": "jax-" + jax.__version__ + "-cpu",
        "strands": a.strands, "points": a.points, "sides": a.sides,
        "forward_ms": round(fwd, 3), "backward_ms": round(bwd, 3),
        "forward_vertices_only_ms": round(fwd_v, 3),
        "devices": str(jax.devices()),
    }))


if __name__ == "__main__":
    main()
