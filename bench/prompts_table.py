#!/usr/bin/env python3
"""Prints the docs/prompts.md table from a `strandhead batch` output folder.

    strandhead batch crates/head/tests/paper_prompts.txt -o /tmp/batch30 --no-turntable -q
    python3 bench/prompts_table.py /tmp/batch30
"""
import json
import pathlib
import sys

root = pathlib.Path(sys.argv[1])
rows, passed, fails = [], 0, {}
for d in sorted(p for p in root.iterdir() if p.is_dir() and (p / "report.json").is_file()):
    r = json.loads((d / "report.json").read_text())
    m, a = r["metrics"], r["acceptance"]
    li, lf = r["losses_init"], r["losses_final"]
    terms = ["ori", "cur", "bbox", "face", "colli"]
    worse = [t for t in terms if not (lf[t] < li[t] or (li[t] == 0 and lf[t] == 0))]
    dev = abs(m["c_mean"] - m["c_target"]) / m["c_target"] if m["c_target"] else 0.0
    ok = all(a.values())
    passed += ok
    for k, v in a.items():
        if not v:
            fails[k] = fails.get(k, 0) + 1
    idx = int(d.name.split("-")[0])
    total = sum(r["timings_s"].values())
    rows.append(
        f"| {idx} | {r['prompt']} | {r['spec']['hair']['style']} | {100 * m['collision_fraction']:.3f} | "
        f"{100 * m['face_fraction']:.2f} | {m['cs_ori']:.3f} | {m['c_mean']:.3f} / {m['c_target']:.2f} ({100 * dev:.0f} %) | "
        f"{'yes' if not worse else 'no: ' + ', '.join(worse)} | {li['total']:.0f} → {lf['total']:.0f} | "
        f"{r['timings_s'].get('refine', 0):.1f} | {total:.1f} | {'**pass**' if ok else 'fail'} |"
    )
print(f"**Result: {passed} of {len(rows)} pass every threshold.** Failing checks: {fails or 'none'}\n")
print("| # | prompt | style | collision % | face % | CS_ori | C_mean / C_target (dev.) | every loss lower | L total init → final | refine s | total s | all |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
print("\n".join(rows))
