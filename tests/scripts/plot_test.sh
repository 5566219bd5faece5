#!/bin/bash
# scripts/plot groups runs as `mira report` does and says what it draws, checked on its --spec
# output (no matplotlib: a stand-in that fails on import is first on PYTHONPATH) over run folders
# made here: two MIRA configs of one env that differ in llm.online_budget (3 and 2 done runs, and
# a running one), 3 PPO runs that never reach the return threshold, and a run of another
# experiment on a smaller grid.
# Usage: plot_test.sh MIRA_BINARY SOURCE_DIR
set -euo pipefail
mira="$1"
src="$2"
py=/usr/bin/python3
t="$(mktemp -d /tmp/mira-plot.XXXXXX)"
trap 'rm -rf "$t"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

# Run folders as mira writes them (meta.json, config.yaml, progress.csv), curves made up.
"$py" - "$t" <<'PY'
import json, os, sys
root = sys.argv[1]

def run(path, experiment, variant, method, seed, status, size, budget, top, rows=20):
    d = os.path.join(root, path)
    os.makedirs(d)
    with open(os.path.join(d, "meta.json"), "w") as f:
        json.dump({"format": "mira-meta-v1", "experiment": experiment, "variant": variant,
                   "method": method, "env": "doorkey", "status": status,
                   "seeds": {"run": seed}}, f)
    llm = f"llm:\n  online_budget: {budget}\n" if method == "mira" else ""
    with open(os.path.join(d, "config.yaml"), "w") as f:
        f.write(f"experiment: {experiment}\nvariant: {variant}\nseed: {seed}\nmethod: {method}\n"
                f"threads: 1\nenv:\n  name: doorkey\n  size: {size}\n  obs: rgb\n{llm}"
                f"train:\n  total_frames: 20000\n")
    cols = ["time/total_timesteps", "time/iterations", "time/time_elapsed",
            "rollout/ep_rew_mean", "rollout/success_rate"]
    if method == "mira":
        cols += ["llm/queries_offline", "llm/queries_online", "shaping/xi", "shaping/eta",
                 "shaping/xi_over_eta", "memory/nodes"]
    lines = [",".join(cols)]
    for i in range(1, rows + 1):
        ret = top * i / rows
        row = [1000 * i + 7 * seed, i, 0.5 * i, ret, min(1.0, ret + 0.1)]
        if method == "mira":
            xi, eta = 0.2 * (1 - i / (2 * rows)), 0.5
            row += [4, min(i, budget), xi, eta, xi / eta, 3 + i]
        lines.append(",".join(str(v) for v in row))
    with open(os.path.join(d, "progress.csv"), "w") as f:
        f.write("\n".join(lines) + "\n")

for s, top in [(0, 0.9), (1, 0.8), (2, 0.55)]:
    run(f"q/runs/q/b10/seed{s}", "q", "b10", "mira", s, "done", 8, 10, top)
for s in (0, 1):
    run(f"q/runs/q/b20/seed{s}", "q", "b20", "mira", s, "done", 8, 20, 0.9)
run("q/runs/q/b20/seed2", "q", "b20", "mira", 2, "running", 8, 20, 0.3, rows=5)
for s in range(3):
    run(f"q/runs/q/ppo/seed{s}", "q", "ppo", "ppo", s, "done", 8, 0, 0.55)
run("other/mira/seed0", "other", "mira", "mira", 0, "done", 5, 10, 0.9)
PY
mkdir -p "$t/nompl/matplotlib"
echo 'raise ImportError("scripts/plot --spec must not import matplotlib")' \
  > "$t/nompl/matplotlib/__init__.py"
plot() { PYTHONPATH="$t/nompl" MIRA_BIN="$mira" "$src/scripts/plot" "$@"; }

# Default grouping (by config), a return threshold the PPO runs never reach.
plot "$t/q/runs" --return-threshold 0.6 --spec "$t/spec.json" > /dev/null 2> "$t/err" ||
  { cat "$t/err"; fail "scripts/plot --spec"; }
grep -q "not done" "$t/err" || { cat "$t/err"; fail "no note on the running run"; }
"$py" - "$t" <<'PY' || fail "the figures of the default grouping (above)"
import json, sys
t = sys.argv[1]
d = json.load(open(f"{t}/spec.json"))
figs = {f["file"]: f for f in d["figures"]}
def check(cond, what):
    if not cond:
        print(what)
        sys.exit(1)

check(set(figs) == {"return.png", "success.png", "schedules.png", "memory.png",
                    "return_per_query.png", "time_to_return.png", "time_2k_iterations.png"},
      f"figures: {sorted(figs)}")
check(d["left_out"] == [f"{t}/q/runs/q/b20/seed2"], f"left out: {d['left_out']}")
check(d["return_threshold"] == 0.6, f"return threshold {d['return_threshold']}")
for f in d["figures"]:
    check("experiment q" in f["title"] and "env doorkey" in f["title"] and
          "size 8" in f["title"], f"{f['file']}: title {f['title']!r}")
    check("left out" in f["caption"], f"{f['file']}: caption {f['caption']!r}")

# One series per config, with its runs counted; the running run in none of them.
series = {s["group"]: s for s in figs["return.png"]["panels"][0]["series"]}
check(len(series) == 3, f"return.png series: {sorted(series)}")
b10 = [g for g in series if "llm.online_budget=10" in g]
b20 = [g for g in series if "llm.online_budget=20" in g]
ppo = [g for g in series if g.startswith("ppo/doorkey")]
check(len(b10) == 1 and len(b20) == 1 and len(ppo) == 1, f"groups: {sorted(series)}")
b10, b20, ppo = b10[0], b20[0], ppo[0]
for g, n in [(b10, 3), (b20, 2), (ppo, 3)]:
    check(series[g]["n"] == n and f"(n={n})" in series[g]["label"], f"{g}: {series[g]}")
for f in ("return.png", "success.png"):
    check("std" in figs[f]["band"] and figs[f]["band"] in figs[f]["caption"],
          f"{f}: band {figs[f]['band']!r}")
# Runs start 7 frames apart per seed: the mean is solid only where all three have rows.
check(series[b10]["x_all_runs"] == [1014.0, 20000.0], f"{b10}: {series[b10]['x_all_runs']}")

# The schedules, labelled as such, for the MIRA groups only.
panels = figs["schedules.png"]["panels"]
labels = [p["ylabel"] for p in panels]
check(len(panels) == 3 and "ξ (shaping/xi)" in labels[0] and "η (shaping/eta)" in labels[1]
      and "ξ/η (shaping/xi_over_eta" in labels[2], f"schedules: {labels}")
check(all(sorted(s["group"] for s in p["series"]) == sorted([b10, b20]) for p in panels),
      "schedules: groups")

bars = {f: {b["label"]: b for b in figs[f]["bars"]}
        for f in ("return_per_query.png", "time_to_return.png", "time_2k_iterations.png")}
check(all(set(b) == set(series) for b in bars.values()), f"bars: {bars}")
never = bars["time_to_return.png"][ppo]
check(never["empty"] and never["iqm"] is None and never["annotation"] == "never reached (0/3)",
      f"never reached: {never}")
check(bars["time_to_return.png"][b10]["annotation"] == "2/3",
      f"b10: {bars['time_to_return.png'][b10]}")
check(bars["return_per_query.png"][ppo]["annotation"] == "no LLM queries (0/3)",
      f"ppo per query: {bars['return_per_query.png'][ppo]}")
check(bars["time_2k_iterations.png"][ppo]["iqm"] == 1000.0,
      f"2k iterations: {bars['time_2k_iterations.png'][ppo]}")
for f, group_bars in bars.items():
    for label, b in group_bars.items():
        check(len(b["values"]) == b["n"], f"{f} {label}: values")
        if b["iqm"] is not None and b["iqm"] >= 0:
            check(b["low"] >= 0 and min(b["yerr"]) >= 0 and
                  abs(b["iqm"] - b["yerr"][0] - b["low"]) < 1e-9 and
                  abs(b["iqm"] + b["yerr"][1] - b["high"]) < 1e-9, f"{f} {label}: {b}")
PY

# --by and --all-runs go to the report: the running run joins its variant.
plot "$t/q/runs" --by variant --all-runs --spec "$t/by.json" > /dev/null 2>&1 || fail "--by variant"
"$py" - "$t/by.json" <<'PY' || fail "--by variant --all-runs (above)"
import json, sys
d = json.load(open(sys.argv[1]))
ret = next(f for f in d["figures"] if f["file"] == "return.png")
n = {s["group"]: s["n"] for s in ret["panels"][0]["series"]}
if n != {"b10": 3, "b20": 3, "ppo": 3} or d["left_out"]:
    print(f"groups {n}, left out {d['left_out']}")
    sys.exit(1)
PY

# Runs of two experiments and sizes: the title says so.
plot "$t/q/runs" "$t/other" --spec - 2>/dev/null > "$t/mixed.json" || fail "two experiments"
"$py" - "$t/mixed.json" <<'PY' || fail "title over two experiments (above)"
import json, sys
d = json.load(open(sys.argv[1]))
for f in d["figures"]:
    if not ("experiment various" in f["title"] and "size various" in f["title"] and
            "env doorkey" in f["title"]):
        print(f"{f['file']}: {f['title']!r}")
        sys.exit(1)
PY

# A grouping key the report does not know: its message and a failing exit.
rc=0
plot "$t/q/runs" --by nosuchkey --spec "$t/bad.json" 2> "$t/bad.err" || rc=$?
[ "$rc" != 0 ] || fail "--by nosuchkey exited 0"
grep -q "nosuchkey" "$t/bad.err" || { cat "$t/bad.err"; fail "--by nosuchkey: no message"; }
[ ! -e "$t/bad.json" ] || fail "--by nosuchkey wrote a spec"
echo "plot_test: ok"
