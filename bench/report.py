#!/usr/bin/env python3
"""Turns vqm_bench_cpu --benchmark_out=x.json (--benchmark_out_format=json) into the markdown
tables of bench/NOTES.md: median over repetitions, items/s, GB/s (bytes read + written, 1e9), the
fraction of the 2-thread memcpy row that moves the same bytes, and the fraction of the fastest
copy row (memcpy, STREAM copy or a non-temporal copy, 1 or 2 threads) of the same bytes, both
by medians. The best repetition is printed beside the median: on a shared machine other work
only ever slows a run down, so best-of-N (meshoptimizer's practice) shows the least disturbed
repetition, but with one or two iterations per repetition it is also the noisiest, so the
fractions use medians. Spread is (max - min) / median of bytes/s over the repetitions.

    python3 bench/report.py results.json [more.json ...]
"""
import json
import re
import statistics
import sys


def rows(paths):
    runs = {}
    context = {}
    for path in paths:
        with open(path) as f:
            data = json.load(f)
        context = data.get("context", context)
        for b in data["benchmarks"]:
            if b.get("run_type") == "aggregate" or b.get("error_occurred"):
                continue
            name = re.sub(r"(/\d+)*/real_time$", "", b["name"])
            runs.setdefault(name, []).append(b)
    out = {}
    for name, bs in runs.items():
        out[name] = {
            "time_ms": statistics.median(b["real_time"] for b in bs) * {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[bs[0]["time_unit"]],
            "items": statistics.median(b["items_per_second"] for b in bs),
            "bytes": statistics.median(b["bytes_per_second"] for b in bs),
            "best": max(b["bytes_per_second"] for b in bs),
            "best_items": max(b["items_per_second"] for b in bs),
            "reps": len(bs),
            "spread": (max(b["bytes_per_second"] for b in bs) - min(b["bytes_per_second"] for b in bs))
            / statistics.median(b["bytes_per_second"] for b in bs) if len(bs) > 1 else 0.0,
        }
    return out, context


def size_of(name):
    m = re.search(r"/(\d+M)(/|$)", name)
    return m.group(1) if m else None


def memcpy_row(name, table):
    """The 2-thread memcpy row that moves the same bytes as `name`, if any."""
    size = size_of(name)
    if not size:
        return None
    typ = "double/" if "/double/" in name else ""
    return table.get("memcpy/" + typ + size + "/threads:2")


def best_copy(name, table, key="bytes"):
    """The fastest copy (memcpy, STREAM copy, non-temporal copy; any thread count) of the same bytes."""
    size = size_of(name)
    if not size:
        return None
    if "/double/" in name:
        keys = [k for k in table if k.startswith("memcpy/double/" + size + "/")]
    else:
        keys = [k for k in table if re.match(r"(memcpy|stream_copy|copy_nt|copy_nt512)/" + size + "/", k)]
    rows = [table[k] for k in keys]
    return max(rows, key=lambda r: r[key]) if rows else None


def main():
    table, context = rows(sys.argv[1:])
    print("Machine: %s, %s CPUs at %s MHz; load average at start %s; %s" % (
        context.get("host_name", "?"), context.get("num_cpus", "?"), context.get("mhz_per_cpu", "?"),
        context.get("load_avg", "?"), context.get("date", "?")))
    print()
    print("| row | median ms | items/s (median) | GB/s median | GB/s best | of memcpy 2T | of best copy | spread | reps |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, r in table.items():
        roof, best = memcpy_row(name, table), best_copy(name, table)
        frac = "%.2f" % (r["bytes"] / roof["bytes"]) if roof else ""
        fbest = "%.2f" % (r["bytes"] / best["bytes"]) if best else ""
        items = r["items"]
        items_s = "%.2f G" % (items / 1e9) if items >= 1e9 else "%.1f M" % (items / 1e6)
        print("| %s | %.3f | %s | %.1f | %.1f | %s | %s | %.0f%% | %d |" % (
            name, r["time_ms"], items_s, r["bytes"] / 1e9, r["best"] / 1e9, frac, fbest, 100 * r["spread"], r["reps"]))


if __name__ == "__main__":
    main()
