#!/usr/bin/python3
"""Markdown table and PNG chart of benchmark results: points a second by method and size, with
the memory roofline (the 2-thread memcpy of the same points) drawn as a line.

    /usr/bin/python3 bench/chart.py RESULTS.json [MORE.json ...] --markdown OUT.md --png OUT.png
        [--title TEXT] [--include REGEX ...] [--roofline REGEX]

Inputs, told apart by their contents:
  - Google Benchmark JSON (vqm_bench_cpu / vqm_bench_gpu --benchmark_out=F
    --benchmark_out_format=json): each row's name holds its size ("/64M/" = 64 Mi points,
    "native_small/4096/" = 4096 points); the method is the name without it.
  - `vqm bench --json F`: each row's device, job, layout, form and timing make the method, its
    size the size; "host_memcpy" is the roofline (its bytes are those of `size` packed points).
Every row's figure is the median over its repetitions. Only rows counted in points are charted
(joints rows go into the table only). The roofline rows (--roofline, default: memcpy on 2
threads, and vqm bench's host memcpy) are drawn as a thick dashed line, in packed-point
equivalents (bytes a second / 24: 12 bytes read + 12 written per point). --include keeps only
methods matching one of the regexes (the roofline always stays). The table gives items a second
and, in brackets, the fraction of the roofline at the same size in points: points a second
over the roofline's packed points a second (its bytes a second / 24). For packed rows that is
also the ratio of bytes; a row that moves more bytes per point (vec4, PCL's 16-byte PointXYZ)
is compared by the points it transforms, as a user would compare them.

Needs matplotlib (Debian: python3-matplotlib, for /usr/bin/python3).
"""
import argparse
import json
import os
import re
import statistics
import sys

PACKED_POINT_BYTES = 24.0  # 12 read + 12 written
DEFAULT_ROOFLINE = r"^memcpy/(2t/|\d+M/threads:2$|threads:2$|2t$)|^host memcpy$"
# What Google Benchmark appends to a registered name: the Args, then the timing.
TIME_SUFFIX = re.compile(r"(/\d+)*(/(real|manual)_time)?$")


class Series:
    """One method: {size: [items/s, ...]}, {size: [bytes/s, ...]}, its unit."""

    def __init__(self, unit, source):
        self.unit = unit
        self.source = source  # index of the input file it first came from
        self.items = {}
        self.bytes = {}

    def add(self, size, items, bytes_):
        self.items.setdefault(size, []).append(items)
        self.bytes.setdefault(size, []).append(bytes_)

    def median_items(self, size):
        return statistics.median(self.items[size])

    def median_bytes(self, size):
        return statistics.median(self.bytes[size])


def split_size(name):
    """(method, points) of a Google Benchmark row name, or (name, None) when it has no size."""
    parts = name.split("/")
    for i, p in enumerate(parts):
        m = re.fullmatch(r"(\d+)M", p)
        if m:
            return "/".join(parts[:i] + parts[i + 1:]), int(m.group(1)) << 20
    if parts[0] == "native_small" and len(parts) > 1 and parts[1].isdigit():
        return "/".join(parts[:1] + parts[2:]), int(parts[1])
    return name, None


def read_google_benchmark(data, series, sources):
    runs = {}
    for b in data.get("benchmarks", []):
        if b.get("error_occurred") or b.get("skipped"):
            continue
        if b.get("run_type") == "aggregate":
            continue
        name = TIME_SUFFIX.sub("", b.get("run_name", b["name"]), count=1)
        runs.setdefault(name, []).append(b)
    if not runs:  # only aggregates were written (--benchmark_report_aggregates_only)
        for b in data.get("benchmarks", []):
            if b.get("aggregate_name") == "median" and not b.get("error_occurred"):
                name = TIME_SUFFIX.sub("", b.get("run_name", b["name"]), count=1)
                runs.setdefault(name, []).append(b)
    for name, bs in runs.items():
        method, size = split_size(name)
        if size is None:
            size = 0
        unit = "joints" if method.startswith(("hierarchy", "gpu_hierarchy")) else "points"
        s = series.setdefault(method, Series(unit, len(sources)))
        for b in bs:
            s.add(size, b.get("items_per_second", 0.0), b.get("bytes_per_second", 0.0))
    ctx = data.get("context", {})
    sources.append("%s: %s, %s CPUs, load average %s%s" % (
        ctx.get("date", "?"), ctx.get("executable", "google benchmark").split("/")[-1],
        ctx.get("num_cpus", "?"), ctx.get("load_avg", "?"),
        ", device " + ctx["vqm_gpu_device"] if "vqm_gpu_device" in ctx else ""))


def vqm_method(row):
    parts = [row["job"], row["layout"], row["form"], row["timing"]]
    return "%s: %s" % (row["device"], " ".join(p for p in parts if p and p != "-"))


def times_or_median(row):
    return row.get("times_s") or [row["median_s"]]


def read_vqm_bench(data, series, sources):
    size = int(data["options"]["size"])
    host = data.get("host_memcpy")
    if host:
        s = series.setdefault("host memcpy", Series("points", len(sources)))
        for t in times_or_median(host):
            s.add(size, host["bytes"] / t / PACKED_POINT_BYTES, host["bytes"] / t)
    for row in data.get("rows", []):
        unit = row.get("unit", "points")
        s = series.setdefault(vqm_method(row),
                             Series(unit if unit != "bytes" else "points", len(sources)))
        for t in times_or_median(row):
            items = row["bytes"] / t / PACKED_POINT_BYTES if unit == "bytes" else row["size"] / t
            s.add(int(row["size"]) if unit != "bytes" else size, items, row["bytes"] / t)
    devices = "; ".join("%s (%s)" % (d["name"], d.get("driver", "")) for d in data.get("devices", []))
    sources.append("vqm bench on %s; %s; %s repetitions" % (
        data.get("machine", {}).get("description", "?"), devices, data["options"].get("repetitions")))


def load(paths):
    series, sources = {}, []
    for path in paths:
        try:
            with open(path) as f:
                data = json.load(f)
            if not isinstance(data, dict):
                raise ValueError("not a JSON object")
            if "benchmarks" in data:
                read_google_benchmark(data, series, sources)
            elif "rows" in data and "options" in data:
                read_vqm_bench(data, series, sources)
            else:
                raise ValueError("neither Google Benchmark nor vqm bench JSON")
        except OSError as e:
            raise ValueError("%s: %s" % (path, e.strerror))
        except (ValueError, KeyError, TypeError, ZeroDivisionError) as e:
            raise ValueError("%s: %s" % (path, e))
    return series, sources


def size_label(n):
    if n == 0:
        return "-"
    if n % (1 << 20) == 0:
        return "%dM" % (n >> 20)
    if n % 1024 == 0:
        return "%dK" % (n >> 10)
    return str(n)


def rate_label(x):
    for scale, suffix in ((1e9, " G"), (1e6, " M"), (1e3, " k")):
        if x >= scale:
            return "%.3g%s" % (x / scale, suffix)
    return "%.3g" % x


def roofline_bytes(series, roof_methods, size, source=None):
    """The roofline's bytes a second at `size`: from the same input file as the row (the same
    run) where that file has one, else the highest of all."""
    values = [series[m].median_bytes(size) for m in roof_methods if size in series[m].bytes]
    same = [series[m].median_bytes(size) for m in roof_methods
            if size in series[m].bytes and series[m].source == source]
    if same:
        return max(same)
    return max(values) if values else None


def markdown(series, roof_methods, sources, title):
    sizes = sorted({z for s in series.values() for z in s.items})
    lines = ["# " + title, ""] if title else []
    lines += ["Sources: " + "; ".join(sources), "",
              "Items a second (median), and in brackets the fraction of the roofline "
              "(%s; the one of the same input file, i.e. the same run, where it has one) at "
              "the same size, in packed points a second (its bytes a second / 24: 12 bytes "
              "read + 12 written per point)." %
              ", ".join(roof_methods) if roof_methods else "Items a second (median).", ""]
    lines.append("| method | unit | " + " | ".join(size_label(z) for z in sizes) + " |")
    lines.append("|---|---|" + "---:|" * len(sizes))
    for method in sorted(series, key=lambda m: (m not in roof_methods, m)):
        s = series[method]
        cells = []
        for z in sizes:
            if z not in s.items:
                cells.append("")
                continue
            cell = rate_label(s.median_items(z))
            roof = roofline_bytes(series, roof_methods, z, s.source)
            if roof and s.unit == "points" and z != 0:
                cell += " (%.2f)" % (s.median_items(z) / (roof / PACKED_POINT_BYTES))
            cells.append(cell)
        lines.append("| %s | %s/s | %s |" % (method, s.unit, " | ".join(cells)))
    return "\n".join(lines) + "\n"


def chart(series, roof_methods, sources, title, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 6.2), dpi=100)
    charted = [m for m, s in series.items() if s.unit == "points" and any(z > 0 for z in s.items)]
    roof_sizes = sorted({z for m in roof_methods for z in series[m].bytes if z > 0})
    if roof_sizes:
        ys = [roofline_bytes(series, roof_methods, z) / PACKED_POINT_BYTES for z in roof_sizes]
        ax.plot(roof_sizes, ys, color="black", linestyle="--", linewidth=3, marker="s",
                label="roofline: %s (bytes/s / 24 B per point)" % ", ".join(roof_methods),
                zorder=3)
    markers = "o^vD<>pP*Xh"
    colors = plt.get_cmap("tab20").colors
    for i, method in enumerate(sorted(m for m in charted if m not in roof_methods)):
        s = series[method]
        zs = sorted(z for z in s.items if z > 0)
        ax.plot(zs, [s.median_items(z) for z in zs], marker=markers[i % len(markers)],
                color=colors[(2 * i) % 20 + (2 * i // 20) % 2], linewidth=1.4, label=method)
    ax.set_xscale("log", base=2)
    all_sizes = sorted({z for m in charted for z in series[m].items if z > 0})
    if all_sizes:
        ax.set_xticks(all_sizes)
        ax.set_xticklabels([size_label(z) for z in all_sizes])
        ax.minorticks_off()
    ax.set_yscale("log")
    ax.set_xlabel("points per run")
    ax.set_ylabel("points a second (median)")
    ax.set_title(title or "vqm point transform throughput")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.text(0.01, 0.005, "\n".join(sources)[:600], fontsize=6, va="bottom")
    fig.tight_layout(rect=(0, 0.04 + 0.012 * len(sources), 1, 1))
    tmp = path + ".tmp.png"
    fig.savefig(tmp, format="png", bbox_inches="tight")
    plt.close(fig)
    os.replace(tmp, path)


def write_text(path, text):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("inputs", nargs="+")
    p.add_argument("--markdown", help="write the markdown table here")
    p.add_argument("--png", help="write the chart here")
    p.add_argument("--title", default="")
    p.add_argument("--include", action="append", default=[],
                   help="keep only methods matching this regex (repeatable)")
    p.add_argument("--roofline", default=DEFAULT_ROOFLINE, help="regex of the roofline methods")
    a = p.parse_args(argv)
    if not a.markdown and not a.png:
        p.error("nothing to do: give --markdown and/or --png")
    try:
        series, sources = load(a.inputs)
    except ValueError as e:
        print("chart.py: %s" % e, file=sys.stderr)
        return 1
    roof = re.compile(a.roofline)
    roof_methods = sorted(m for m in series if roof.search(m))
    if a.include:
        keep = [re.compile(r) for r in a.include]
        series = {m: s for m, s in series.items()
                  if m in roof_methods or any(k.search(m) for k in keep)}
    if not series:
        print("chart.py: no rows in %s" % ", ".join(a.inputs), file=sys.stderr)
        return 1
    if a.markdown:
        write_text(a.markdown, markdown(series, roof_methods, sources, a.title))
    if a.png:
        chart(series, roof_methods, sources, a.title, a.png)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
