"""Block means of a train.py log's progress lines (jumps and survival per finished episode, landing,
bc loss), per BLOCK iterations; iterations whose episodes did not end print '-' and are skipped.

    python docs/results/2026-12-21_cpu_bc_finetune/blocks.py LOG [BLOCK]
"""
import re
import sys

log, block = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 20
rows = []
for line in open(log):
    m = re.match(r"it (\d+)/\d+ \|", line)
    if not m:
        continue
    get = lambda key, unit="": (lambda g: float(g.group(1)) if g else None)(re.search(rf"{key} ([-\d.]+){unit}", line))  # noqa: E731
    rows.append((int(m.group(1)), get("jumps"), get("survival", "s"), get("landing", "%"), get("bc")))
print(f"{'iterations':>12} | jumps/episode | survival s | landing % | bc loss | iterations with episodes")
for start in range(1, rows[-1][0] + 1, block):
    sel = [r for r in rows if start <= r[0] < start + block]
    mean = lambda i: (lambda v: f"{sum(v) / len(v):.2f}" if v else "-")([r[i] for r in sel if r[i] is not None])  # noqa: E731
    n = sum(r[1] is not None for r in sel)
    print(f"{start:>5}-{start + block - 1:<6} | {mean(1):>13} | {mean(2):>10} | {mean(3):>9} | {mean(4):>7} | {n}")
