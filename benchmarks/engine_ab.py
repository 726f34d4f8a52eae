"""A/B of the offline study engine: this checkout against another one, runs alternated.

Usage (after ``source .venv/bin/activate && source install/setup.bash``):

    git worktree add /tmp/baseline <commit>
    python benchmarks/engine_ab.py --baseline /tmp/baseline --rounds 3

Each round runs, in a fresh process each, this checkout's engine and the baseline's (source
trees on PYTHONPATH, the same interpreter and venv): one cold run, then ``--runs`` warm runs
of the paper's study without the closed-loop optimum (``StudySettings(optimal=False)``),
and prints the minimum and median warm time of each and their ratio. Runs alternate so both
see the same machine load.
"""
import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys

PACKAGES = ('quad_sim', 'altitude_lqr', 'pareto_planner', 'analysis')
ROOT = pathlib.Path(__file__).resolve().parents[1]

CHILD = '''
import json, sys, time
try:
    from analysis.study import offline_study          # session 3 layout
except ImportError:
    from analysis import offline_study                # earlier layout
offline_study.run_offline_study()
settings = offline_study.StudySettings(optimal=False)
times = []
for _ in range(int(sys.argv[1])):
    start = time.perf_counter()
    offline_study.run_offline_study(settings)
    times.append(time.perf_counter() - start)
print(json.dumps(times))
'''


def run(tree: pathlib.Path, runs: int) -> list[float]:
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(str(tree / 'src' / p) for p in PACKAGES)
    env.setdefault('AMENT_PREFIX_PATH', str(tree))
    out = subprocess.run([sys.executable, '-c', CHILD, str(runs)], env=env, cwd='/',
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--baseline', required=True, type=pathlib.Path,
                        help='another checkout (e.g. a git worktree of an earlier commit)')
    parser.add_argument('--rounds', type=int, default=3, help='alternated rounds (default 3)')
    parser.add_argument('--runs', type=int, default=9, help='warm runs per process (default 9)')
    args = parser.parse_args()
    rows = []
    for r in range(args.rounds):
        this, base = run(ROOT, args.runs), run(args.baseline, args.runs)
        rows.append((min(this), statistics.median(this), min(base), statistics.median(base)))
        print(f'round {r + 1}: this min {rows[-1][0]:.4f} s median {rows[-1][1]:.4f} s | '
              f'baseline min {rows[-1][2]:.4f} s median {rows[-1][3]:.4f} s | ratio of '
              f'medians (baseline/this) {rows[-1][3] / rows[-1][1]:.3f}', flush=True)
    ratios = [b / t for _, t, _, b in rows]
    print(f'median ratio baseline/this over {args.rounds} rounds: '
          f'{statistics.median(ratios):.3f} (> 1: this checkout is faster)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
