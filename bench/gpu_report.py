#!/usr/bin/env python3
"""Table of a vqm_bench_gpu --benchmark_out JSON file: Mpts/s (or joints/s), GB/s, and the
fraction of the 1- and 2-thread memcpy rows of the same size in the same run.

    python3 bench/gpu_report.py bench.json [--markdown]

With repetitions, the median aggregates are used (else the single runs)."""
import json
import re
import sys


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    markdown = "--markdown" in sys.argv
    if len(args) != 1:
        print(__doc__, file=sys.stderr)
        return 2
    with open(args[0]) as f:
        data = json.load(f)
    rows = data.get("benchmarks", [])
    medians = [r for r in rows if r.get("aggregate_name") == "median"]
    if medians:
        rows = medians
    else:
        rows = [r for r in rows if r.get("run_type", "iteration") == "iteration"]

    def base(name):
        return re.sub(r"/(real|manual)_time(_median)?$|_median$", "", name)

    memcpy = {}
    for r in rows:
        m = re.match(r"memcpy/(\d)t/(\w+)", base(r["name"]))
        if m:
            memcpy[(m.group(1), m.group(2))] = r.get("bytes_per_second", 0.0)

    ctx = data.get("context", {})
    print("# %s, %s, load average %s" % (ctx.get("date", "?"), ctx.get("vqm_gpu_device", "?"),
                                         ctx.get("load_avg", "?")))
    head = ("row", "items/s (M)", "GB/s", "/memcpy 1t", "/memcpy 2t")
    if markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
    else:
        print("%-62s %12s %8s %10s %10s" % head)
    for r in rows:
        name = base(r["name"])
        if r.get("error_occurred"):
            cells = (name, "error: " + r.get("error_message", ""), "", "", "")
        else:
            size = name.rsplit("/", 1)[-1]
            bps = r.get("bytes_per_second", 0.0)
            ips = r.get("items_per_second", 0.0)
            f1 = memcpy.get(("1", size))
            f2 = memcpy.get(("2", size))
            cells = (name, "%.1f" % (ips / 1e6), "%.2f" % (bps / 1e9),
                     "%.3f" % (bps / f1) if f1 else "-", "%.3f" % (bps / f2) if f2 else "-")
        if markdown:
            print("| " + " | ".join(cells) + " |")
        else:
            print("%-62s %12s %8s %10s %10s" % cells)
    return 0


if __name__ == "__main__":
    sys.exit(main())
