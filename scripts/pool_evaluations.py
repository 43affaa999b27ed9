#!/usr/bin/env python3
# Pooled distance per failure over evaluation files (`forestpilot evaluate --out FILE`), with the
# exact 95% Poisson interval forestpilot prints for one (eval/metrics.hpp):
#     scripts/pool_evaluations.py runs/s1.json runs/s2.json runs/s3.json
import json, math, sys

def cdf(n, lam):  # P(N <= n) for N ~ Poisson(lam)
    term = total = math.exp(-lam)
    for k in range(1, n + 1):
        term *= lam / k
        total += term
    return total

def solve(f, lo, hi):  # f increasing, root in [lo, hi]
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)

def interval(distance, n):
    hi_rate = solve(lambda l: 0.025 - cdf(n, l), 0.0, 10.0 * n + 20.0)  # P(N <= n) = 0.025
    lo_rate = 0.0 if n == 0 else solve(lambda l: (1 - cdf(n - 1, l)) - 0.025, 0.0, 10.0 * n + 20.0)
    return distance / hi_rate, (math.inf if lo_rate == 0 else distance / lo_rate)

if len(sys.argv) < 2:
    sys.exit('usage: pool_evaluations.py EVALUATION.json... (written by forestpilot evaluate --out)')
d = f = 0
for path in sys.argv[1:]:
    try:
        with open(path) as file:
            j = json.load(file)
        # "format" and "version" since version 1; a file without them is of version 1 too
        if j.get('format', 'forestpilot-evaluation') != 'forestpilot-evaluation':
            sys.exit(f'{path}: a {j["format"]} file, not an evaluation of forestpilot evaluate --out')
        if j.get('version', 1) != 1:
            sys.exit(f'{path}: evaluation file version {j["version"]}; this script reads version 1')
        d += float(j['distance_m'])
        f += int(j['failure_count'])
    except (OSError, ValueError, KeyError, TypeError) as e:
        sys.exit(f'{path}: not an evaluation file of forestpilot evaluate --out ({e})')
lo, hi = interval(d, f)
value = f'{d / f:.1f}' if f else 'none'
print(f'{d:.0f} m, {f} failures: {value} [{lo:.1f}, {hi:.1f}] m per failure')
