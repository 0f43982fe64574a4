#!/usr/bin/env python3
"""Runs MediaPipe's face detector (BlazeFace short range, shipped in the mediapipe wheel,
offline) on plain front renders of the head with every hair group, one PNG per prompt,
and prints the detection rate and a table (issue 17: >= 95 % of the 30 paper prompts).

    pip install mediapipe==0.10.14
    cargo run --release -p strandhead-facehair --example face_preview -- \
        --each crates/head/tests/paper_prompts.txt out/faces
    python3 bench/face_detect.py out/faces crates/head/tests/paper_prompts.txt [--json out.json]
"""
import json
import pathlib
import sys

import mediapipe as mp
import numpy as np
from PIL import Image


def main() -> int:
    if len(sys.argv) < 3:
        print(__doc__)
        return 2
    folder = pathlib.Path(sys.argv[1])
    prompts = [l.strip() for l in pathlib.Path(sys.argv[2]).read_text().splitlines() if l.strip()]
    out_json = sys.argv[sys.argv.index("--json") + 1] if "--json" in sys.argv else None
    rows, found = [], 0
    detector = mp.solutions.face_detection.FaceDetection(model_selection=0, min_detection_confidence=0.5)
    for i, prompt in enumerate(prompts, 1):
        png = folder / f"{i:02}.png"
        if not png.is_file():
            print(f"{png}: missing (render it with face_preview --each)", file=sys.stderr)
            return 1
        img = np.asarray(Image.open(png).convert("RGB"))
        res = detector.process(img)
        dets = res.detections or []
        score = max((d.score[0] for d in dets), default=0.0)
        ok = bool(dets)
        found += ok
        rows.append({"index": i, "prompt": prompt, "detected": ok, "score": round(float(score), 3)})
    rate = found / len(prompts)
    print(f"**MediaPipe 0.10.14 face detection (short range, confidence >= 0.5): {found} of {len(prompts)} "
          f"({100 * rate:.0f} %).**\n")
    print("| # | prompt | face found | score |")
    print("|---|---|---|---|")
    for r in rows:
        print(f"| {r['index']} | {r['prompt']} | {'yes' if r['detected'] else '**no**'} | {r['score']:.2f} |")
    if out_json:
        pathlib.Path(out_json).write_text(json.dumps({"found": found, "total": len(prompts), "rows": rows}, indent=1))
    return 0 if rate >= 0.95 else 1


if __name__ == "__main__":
    sys.exit(main())
