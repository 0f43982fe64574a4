#!/usr/bin/env python3
"""Forward normal pass of the `strandhead bench render` scene with Mesa's llvmpipe
(software OpenGL) through moderngl + EGL, for comparison with our CPU rasteriser.

    strandhead bench render --export /tmp/benchscene      # writes the scene it times
    python3 bench/render_llvmpipe.py /tmp/benchscene [--runs 9] [--no-cull] [--png out.png]

Prints one JSON line {"renderer", "triangles", "size", "forward_ms", "threads"}:
forward_ms is the median wall time of one frame: clear, draw every triangle with a depth
test (camera-space normals interpolated, normalised per fragment, written as (n+1)/2 on
black), and read the 8-bit RGB image back to the host (glReadPixels + finish), which is the
same work our forward does (ours also antialiases silhouettes; llvmpipe here does not).
Vertex data is uploaded once, outside the timing, as a GPU renderer would keep it.
Back faces are culled unless --no-cull (as in our default bench).

Needs: pip install moderngl numpy; Debian packages libegl1 libgl1-mesa-dri libegl-mesa0.
LP_NUM_THREADS sets llvmpipe's thread count (default: all cores).
"""
import argparse
import json
import os
import statistics
import time

import moderngl
import numpy as np

VERTEX = """
#version 330
uniform mat4 view_proj;
uniform mat3 view_rot;
in vec3 in_pos;
in vec3 in_nrm;
out vec3 v_nrm;
void main() {
    gl_Position = view_proj * vec4(in_pos, 1.0);
    v_nrm = view_rot * in_nrm;
}
"""

FRAGMENT = """
#version 330
in vec3 v_nrm;
out vec4 color;
void main() {
    vec3 n = normalize(v_nrm);
    color = vec4(0.5 * (n + 1.0), 1.0);
}
"""


def write_png(path, img):
    """Minimal RGB8 PNG writer (no imaging library needed)."""
    import struct
    import zlib

    h, w, _ = img.shape
    raw = b"".join(b"\x00" + img[y].tobytes() for y in range(h))

    def chunk(tag, body):
        c = struct.pack(">I", len(body)) + tag + body
        return c + struct.pack(">I", zlib.crc32(tag + body) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(png)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("--runs", type=int, default=9)
    ap.add_argument("--no-cull", action="store_true")
    ap.add_argument("--png")
    a = ap.parse_args()
    meta = json.load(open(os.path.join(a.scene, "scene.json")))
    pos = np.fromfile(os.path.join(a.scene, "positions.f32"), dtype="<f4").reshape(-1, 3)
    nrm = np.fromfile(os.path.join(a.scene, "normals.f32"), dtype="<f4").reshape(-1, 3)
    faces = np.fromfile(os.path.join(a.scene, "faces.u32"), dtype="<u4")
    size = int(meta["size"])

    ctx = moderngl.create_context(standalone=True, backend="egl")
    renderer = ctx.info.get("GL_RENDERER", "?")
    prog = ctx.program(vertex_shader=VERTEX, fragment_shader=FRAGMENT)
    prog["view_proj"].write(np.array(meta["view_proj_column_major"], dtype="f4").tobytes())
    prog["view_rot"].write(np.array(meta["view_rotation_column_major"], dtype="f4").tobytes())
    vbo = ctx.buffer(np.hstack([pos, nrm]).astype("f4").tobytes())
    ibo = ctx.buffer(faces.astype("u4").tobytes())
    vao = ctx.vertex_array(prog, [(vbo, "3f 3f", "in_pos", "in_nrm")], index_buffer=ibo, index_element_size=4)
    fbo = ctx.framebuffer(
        color_attachments=[ctx.renderbuffer((size, size), 4)],
        depth_attachment=ctx.depth_renderbuffer((size, size)),
    )
    fbo.use()
    ctx.enable(moderngl.DEPTH_TEST)
    if not a.no_cull:
        ctx.enable(moderngl.CULL_FACE)
        ctx.front_face = "ccw"

    def frame():
        fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
        vao.render(moderngl.TRIANGLES)
        data = fbo.read(components=3)
        ctx.finish()
        return data

    frame()  # warm-up: shader compilation (LLVM JIT) and first-touch allocations
    times = []
    for _ in range(a.runs):
        t0 = time.perf_counter()
        data = frame()
        times.append((time.perf_counter() - t0) * 1e3)
    if a.png:
        img = np.frombuffer(data, dtype=np.uint8).reshape(size, size, 3)[::-1]  # GL rows start at the bottom
        write_png(a.png, img)
    print(json.dumps({
        "renderer": renderer,
        "triangles": int(meta["faces"]),
        "size": size,
        "forward_ms": round(statistics.median(times), 3),
        "cull_back": not a.no_cull,
        "threads": os.environ.get("LP_NUM_THREADS", str(os.cpu_count())),
    }))


if __name__ == "__main__":
    main()
