#!/usr/bin/env python3
"""The soak test (`toolchain/run.sh soak [MINUTES]`, not in CI): the appliance on a looped replay
(`nasion run --loop`, a TMS pulse every second) for MINUTES; each minute the process's resident
memory, open file descriptors and threads from /proc, and from its DeviceStatus on DDS (`nasion
echo device_status --json` in another process) its CPU share and latency p50/p99. Writes
OUT/soak.csv and OUT/soak.svg (the curves) and fails when memory or descriptors grow, when the
run does not last, or when a pulse is lost.

usage: soak.py NASION SESSION_DIR OUT_DIR MINUTES
"""
import json
import re
import os
import signal
import subprocess
import sys
import threading
import time


def proc_figures(pid):
    rss_kb = anon_kb = threads = 0
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                rss_kb = int(line.split()[1])
            elif line.startswith("RssAnon:"):
                anon_kb = int(line.split()[1])
            elif line.startswith("Threads:"):
                threads = int(line.split()[1])
    fds = len(os.listdir(f"/proc/{pid}/fd"))
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    cpu_s = (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    return rss_kb / 1024.0, anon_kb / 1024.0, fds, threads, cpu_s


def svg(rows, path):
    """Small panels: RSS and its anonymous part (MB), descriptors, latency p99 (ms) against
    minutes."""
    panels = [("RSS, MB", 1), ("anonymous RSS, MB", 7), ("open file descriptors", 2),
              ("latency p99, ms", 6)]
    w, h, pad = 640, 170, 40
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h * len(panels)}" '
           'font-family="sans-serif" font-size="11">']
    xs = [r[0] for r in rows]
    for k, (title, col) in enumerate(panels):
        ys = [r[col] for r in rows]
        y0 = k * h
        lo, hi = min(ys), max(ys)
        if hi - lo < 1e-9:
            lo, hi = lo - 1, hi + 1
        span_x = max(xs[-1] - xs[0], 1e-9)

        def px(x):
            return pad + (x - xs[0]) / span_x * (w - 2 * pad)

        def py(y):
            return y0 + h - pad + (lo - y) / (hi - lo) * (h - 2 * pad)

        pts = " ".join(f"{px(x):.1f},{py(y):.1f}" for x, y in zip(xs, ys))
        out.append(f'<text x="{pad}" y="{y0 + 16}">{title} (min {min(ys):.2f}, max '
                   f'{max(ys):.2f}) against minutes 0..{xs[-1]:.0f}</text>')
        out.append(f'<rect x="{pad}" y="{y0 + pad - 10}" width="{w - 2 * pad}" '
                   f'height="{h - 2 * pad + 10}" fill="none" stroke="#999"/>')
        out.append(f'<polyline points="{pts}" fill="none" stroke="#1f77b4" stroke-width="1.5"/>')
    out.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


def main():
    if len(sys.argv) != 5:
        print(__doc__, file=sys.stderr)
        return 2
    nasion, session, out_dir, minutes = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])
    os.makedirs(out_dir, exist_ok=True)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    profile = os.path.join(root, "board/loopback/cyclonedds.xml")
    domain = "42"
    run_log = open(os.path.join(out_dir, "run.log"), "w")
    run = subprocess.Popen(
        [nasion, "run", "--replay", session, "--loop", "--quiet", "--domain", domain,
         "--dds-config", profile, "--pulse-log", os.path.join(out_dir, "pulses.csv"),
         "--duration-s", str(minutes * 60 + 30)],  # past the last sample (t0 + 10 s + minutes)
        stdout=run_log, stderr=subprocess.STDOUT)
    echo = subprocess.Popen(
        [nasion, "echo", "device_status", "--json", "--domain", domain, "--config", profile],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    status = {}

    def read_status():
        for line in echo.stdout:
            try:
                status.update(json.loads(line))
            except ValueError:
                pass

    threading.Thread(target=read_status, daemon=True).start()
    rows = []
    t0 = time.monotonic()
    cpu0 = None
    print(f"{'min':>5} {'RSS MB':>8} {'anon MB':>8} {'fds':>5} {'threads':>7} {'CPU %':>6} "
          f"{'p50 ms':>7} {'p99 ms':>7}")
    ok = True
    try:
        for k in range(int(minutes) + 1):
            target = t0 + 10 + 60 * k  # the first sample once the box is up
            while time.monotonic() < target and run.poll() is None:
                time.sleep(0.5)
            if run.poll() is not None:
                break
            rss, anon, fds, threads, cpu_s = proc_figures(run.pid)
            now = time.monotonic() - t0
            cpu = 0.0 if cpu0 is None else 100 * (cpu_s - cpu0[1]) / (now - cpu0[0])
            cpu0 = (now, cpu_s)
            rows.append((now / 60, rss, fds, threads, cpu, float(status.get("latency_p50_ms", 0)),
                         float(status.get("latency_p99_ms", 0)), anon))
            r = rows[-1]
            print(f"{r[0]:5.1f} {r[1]:8.1f} {r[7]:8.1f} {r[2]:5d} {r[3]:7d} {r[4]:6.1f} "
                  f"{r[5]:7.2f} {r[6]:7.2f}", flush=True)
    finally:
        if run.poll() is None:
            run.send_signal(signal.SIGTERM)
        code = run.wait(timeout=60)
        echo.terminate()
        run_log.close()
    with open(os.path.join(out_dir, "soak.csv"), "w") as f:
        f.write("minute,rss_mb,fds,threads,cpu_percent,latency_p50_ms,latency_p99_ms,"
                "rss_anon_mb\n")
        for r in rows:
            f.write(",".join(f"{v:.3f}" if isinstance(v, float) else str(v) for v in r) + "\n")
    if len(rows) >= 2:
        svg(rows, os.path.join(out_dir, "soak.svg"))
    summary = open(os.path.join(out_dir, "run.log")).read()
    print(summary[-1500:])
    if code != 0:
        print(f"soak: nasion run exited {code}")
        ok = False
    if len(rows) < int(minutes) + 1:
        print(f"soak: the run ended after {len(rows)} of {int(minutes) + 1} samples")
        ok = False
    if len(rows) >= 3:
        # After the first minute (pools, DDS and caches warm), nothing grows. Judged on the
        # anonymous memory (heap, stacks): VmRSS also counts pages of the binary and its
        # libraries the first time a rare path touches them, which is not a leak.
        growth = rows[-1][7] - rows[1][7]
        print(f"soak: RSS {rows[1][1]:.1f} MB at minute 1 -> {rows[-1][1]:.1f} MB at the end "
              f"({rows[-1][1] - rows[1][1]:+.1f} MB), of it anonymous {rows[1][7]:.1f} -> "
              f"{rows[-1][7]:.1f} MB ({growth:+.1f} MB); fds {rows[1][2]} -> {rows[-1][2]}")
        if growth > 8.0:
            print("soak: anonymous memory grew")
            ok = False
        if rows[-1][2] > rows[1][2]:
            print("soak: file descriptors grew")
            ok = False
    pulses_seen = False
    for line in summary.splitlines():
        m = re.search(r"(\d+) TMS pulses \((\d+) without a valid pose, (\d+) lost", line)
        if m:
            pulses_seen = True
            print("soak:", line.strip())
            if int(m.group(1)) == 0 or int(m.group(3)) != 0:
                print("soak: no pulse may be lost (and the session has one every second)")
                ok = False
    if not pulses_seen:
        print("soak: the run's summary has no pulse line")
        ok = False
    print("soak:", "passed" if ok else "FAILED", f"({out_dir}/soak.csv, {out_dir}/soak.svg)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
