"""Issue 14's measurement protocol in one command: cardiomech's rigid stepping against
the numba and C/OpenMP peers, the whole `init` process against the numba peer's 30 000
steps, a coupled `run` against `init`, and whether the two vCPUs run at the same speed
(the condition under which a two-thread ratio means anything). Own code.

Every process is fresh and runs from the same state (the numba peer's `--dump`); the
configurations are interleaved round by round, so a drift of the machine's speed moves
all of them together and the ratios within a round stay comparable. Before each run the
script waits (up to 60 s) until the machine is idle and records the CPU time of other
processes during the run (`foreign_cores`), as `../shared/peers/bench_all.py` does.
A round of every configuration takes 15–30 s, over which this project's VMs can change
speed by 1.5x; `--pairs N` adds N pairs of the numba peer and one configuration run back
to back (seconds apart, the order alternating), whose ratios' median resists that drift;
`--scaling N` likewise N pairs of a one-thread run and a run on all CPUs of each program
(the two-thread speed-up, cardiomech's beside the numba peer's).

Run it with the Python that has numba (`.venv-peers`, see `../shared/peers/README.md`):

    .venv-peers/bin/python peers/compare.py --rounds 3 --threads 1 2 \\
        --cardiomech new=target/release/cardiomech [--cardiomech old=/path/to/old] \\
        [--kernels auto divide division-free] [--pinned] [--quiet 0.95] [--processes] \\
        [--ceiling] [--pairs 12] [--scaling 12] [--no-rigid] --out compare-out

It prints a markdown report (the CPU from `/proc/cpuinfo`, the kernel each
run used, rates and ratios per round, the issue's targets) and appends one JSON line per
run to `OUT/runs.jsonl`.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time
import tomllib

TCK = os.sysconf("SC_CLK_TCK")
CELLS_TIMES_STEPS = None  # set in main: n * n * steps


def cpu_identity():
    """Vendor, model name, family and model of CPU 0, and whether it has AVX-512F."""
    info = {}
    with open("/proc/cpuinfo") as f:
        for line in f:
            if not line.strip():
                break
            key, _, value = line.partition(":")
            info[key.strip()] = value.strip()
    return {
        "vendor": info.get("vendor_id", "?"),
        "model_name": info.get("model name", "?"),
        "family": info.get("cpu family", "?"),
        "model": info.get("model", "?"),
        "avx512f": "avx512f" in info.get("flags", "").split(),
        "cpus": os.cpu_count(),
    }


def busy_ticks():
    with open("/proc/stat") as f:
        x = [int(t) for t in f.readline().split()[1:]]
    user, nice, system, idle, iowait, irq, softirq, steal = x[:8]
    return user + nice + system + irq + softirq + steal


def wait_idle(threshold=0.05, max_wait=60.0):
    """Waits until the machine is busy for less than `threshold` of a core over 1 s."""
    start = time.time()
    while time.time() - start < max_wait:
        b0 = busy_ticks()
        time.sleep(1.0)
        if (busy_ticks() - b0) / TCK < threshold:
            return time.time() - start
    return time.time() - start


def measure(cmd, env=None, wait=True):
    """Runs `cmd` once; returns (stdout, wall seconds, foreign cores during the run)."""
    waited = wait_idle() if wait else 0.0
    b0, c0, t0 = busy_ticks(), os.times(), time.perf_counter()
    p = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    b1, c1 = busy_ticks(), os.times()
    if p.returncode != 0:
        sys.exit(f"compare.py: {' '.join(cmd)} failed:\n{p.stderr.strip()}")
    child = (c1.children_user - c0.children_user) + (c1.children_system - c0.children_system)
    foreign = max((b1 - b0) / TCK - child, 0.0) / wall
    return p.stdout, wall, round(foreign, 3), round(waited, 1)


def json_line(stdout):
    for line in stdout.splitlines():
        if line.strip().startswith("{"):
            return json.loads(line)
    sys.exit(f"compare.py: no JSON line in:\n{stdout}")


class Peers:
    """The numba and C peers and their shared initial state."""

    def __init__(self, peers_dir, out, n):
        self.dir, self.out, self.n = peers_dir, out, n
        self.dump = os.path.join(out, f"dump{n}")
        self.c_bin = os.path.join(out, "ap2d_omp")
        if not os.path.exists(self.c_bin):
            subprocess.check_call(["gcc", "-O3", "-march=native", "-ffast-math", "-fopenmp",
                                   os.path.join(peers_dir, "c", "ap2d_omp.c"), "-o",
                                   self.c_bin, "-lm"])
        if not os.path.exists(os.path.join(self.dump, "v0.f64")):
            subprocess.check_call([sys.executable, os.path.join(peers_dir, "ap2d_numba.py"),
                                   "--n", str(n), "--steps", "200", "--threads", "1",
                                   "--dump", self.dump], stdout=subprocess.DEVNULL)
            import numpy as np
            for name in ("v0", "w0"):
                path = os.path.join(self.dump, name)
                np.load(path + ".npy").astype("<f8").tofile(path + ".f64")

    def numba(self, threads, steps):
        cmd = [sys.executable, os.path.join(self.dir, "ap2d_numba.py"), "--n", str(self.n),
               "--steps", str(steps), "--threads", str(threads)]
        return cmd, None

    def c(self, threads, steps):
        cmd = [self.c_bin, "--n", str(self.n), "--steps", str(steps),
               "--v0", os.path.join(self.dump, "v0.f64"),
               "--w0", os.path.join(self.dump, "w0.f64")]
        return cmd, dict(os.environ, OMP_NUM_THREADS=str(threads))

    def cardiomech(self, binary, threads, steps, precision, kernel, out):
        cmd = [binary, "rigid", "--v0", os.path.join(self.dump, "v0.npy"),
               "--w0", os.path.join(self.dump, "w0.npy"), "--steps", str(steps),
               "--peer-layout", "--threads", str(threads), "--precision", precision,
               "--kernel", kernel, "--out", out]
        return cmd, None


def rate_of(record, cells_times_steps=None):
    return (record.get("cell_updates_per_s")
            or (cells_times_steps or CELLS_TIMES_STEPS) / record["seconds"])


def cardiomech_configs(args, peers, threads):
    """Every cardiomech configuration (binary x precision x kernel) as a `rigid` run on
    `threads` threads: (label, command, environment)."""
    out = os.path.join(args.out, "rigid_out")
    return [(f"{name} {precision} {kernel}",
             *peers.cardiomech(binary, threads, args.steps, precision, kernel, out))
            for name, binary in args.cardiomech
            for precision in args.precisions
            for kernel in args.kernels]


def rigid_rounds(args, peers, log):
    """Interleaved rounds of the peers and every cardiomech configuration."""
    rows = []
    for threads in args.threads:
        for r in range(1, args.rounds + 1):
            quiet = wait_quiet(args, peers, log) if threads > 1 else None
            configs = [("numba", *peers.numba(threads, args.steps)),
                       ("C/OpenMP", *peers.c(threads, args.steps))]
            configs += cardiomech_configs(args, peers, threads)
            for label, cmd, env in configs:
                stdout, wall, foreign, waited = measure(cmd, env)
                rec = json_line(stdout)
                row = dict(kind="rigid", label=label, threads=threads, round=r,
                           rate=rate_of(rec), wall=round(wall, 3), foreign_cores=foreign,
                           waited_s=waited, kernel=rec.get("kernel"), vcpu_balance=quiet,
                           checksum_sum_v=rec.get("checksum_sum_v"))
                log(row)
                rows.append(row)
    return rows


def adjacent_pairs(args, peers, log):
    """With `--pairs N`: for every thread count and cardiomech configuration, N pairs of
    runs of the numba peer and that configuration back to back (the order alternating
    from pair to pair), so that each ratio is taken within seconds, before the VM's
    speed drifts; returns the rows, one per pair."""
    rows = []
    for threads in args.threads:
        numba = ("numba", *peers.numba(threads, args.steps))
        for mine in cardiomech_configs(args, peers, threads):
            label = mine[0]
            for k in range(1, args.pairs + 1):
                rates = {}
                for who, cmd, env in [numba, mine] if k % 2 else [mine, numba]:
                    stdout, _, foreign, _ = measure(cmd, env)
                    rec = json_line(stdout)
                    rates[who] = (rate_of(rec), foreign, rec.get("kernel"))
                row = dict(kind="pair", label=label, threads=threads, pair=k,
                           numba=rates["numba"][0], rate=rates[label][0],
                           ratio=rates[label][0] / rates["numba"][0], kernel=rates[label][2],
                           foreign_cores=max(rates["numba"][1], rates[label][1]))
                log(row)
                rows.append(row)
    return rows


def scaling_pairs(args, peers, log):
    """With `--scaling N`: for the numba peer and every cardiomech configuration, N pairs
    of a one-thread run and a run on all the machine's CPUs back to back (the order
    alternating), so that each speed-up is taken within seconds; returns one row per
    pair."""
    rows, many = [], os.cpu_count()
    programs = [("numba", lambda t: peers.numba(t, args.steps))]
    programs += [(label, lambda t, i=i: cardiomech_configs(args, peers, t)[i][1:])
                 for i, (label, _, _) in enumerate(cardiomech_configs(args, peers, 1))]
    for label, command in programs:
        for k in range(1, args.scaling + 1):
            rates, foreign, kernel = {}, 0.0, None
            for threads in (1, many) if k % 2 else (many, 1):
                stdout, _, f, _ = measure(*command(threads))
                rec = json_line(stdout)
                rates[threads], foreign, kernel = rate_of(rec), max(foreign, f), rec.get("kernel")
            row = dict(kind="scaling", label=label, threads=many, pair=k, one=rates[1],
                       rate=rates[many], speedup=rates[many] / rates[1], kernel=kernel,
                       foreign_cores=foreign)
            log(row)
            rows.append(row)
    return rows


def report_scaling(rows):
    print(f"## Speed-up on {rows[0]['threads']} threads over one (`--scaling`)\n")
    print("Each speed-up is one run on all CPUs over the one-thread run next to it (the "
          "order alternating). Target (issue 14): >= 1.8 on 2 threads for the rigid "
          "stepping at 200² on a quiet machine (the peers manage 1.85x); the numba peer's "
          "is from the same sitting.\n")
    print("| program | kernel | pairs | speed-up: median | quartiles | range | one thread "
          "(range) |\n|---|---|---|---|---|---|---|")
    for label in dict.fromkeys(r["label"] for r in rows):
        mine = [r for r in rows if r["label"] == label]
        ups = [r["speedup"] for r in mine]
        print(f"| {label} | {mine[0]['kernel'] or '–'} | {len(ups)} | {spread(ups)} | "
              f"{span([r['one'] for r in mine], '{:.2e}')} |")
    print()


def spread(values):
    """`median | quartiles | range` table cells of a list of ratios."""
    values = sorted(values)
    q = statistics.quantiles(values, n=4) if len(values) > 1 else values * 3
    return f"{statistics.median(values):.2f} | {q[0]:.2f}–{q[2]:.2f} | {span(values)}"


def report_pairs(pairs):
    print("## Adjacent pairs with the numba peer (`--pairs`)\n")
    print("Each ratio is one cardiomech run over the numba run next to it (the order "
          "alternating). Targets (issue 14): `f64` >= 1.3, `f32` >= 2 on 2 threads.\n")
    print("| threads | configuration | kernel | pairs | ratio: median | quartiles | range | "
          "numba's rate (range) |\n|---|---|---|---|---|---|---|---|")
    for key in dict.fromkeys((r["threads"], r["label"]) for r in pairs):
        mine = [r for r in pairs if (r["threads"], r["label"]) == key]
        ratios = [r["ratio"] for r in mine]
        print(f"| {key[0]} | {key[1]} | {mine[0]['kernel'] or '–'} | {len(ratios)} | "
              f"{spread(ratios)} | {span([r['numba'] for r in mine], '{:.2e}')} |")
    print()


def pinned_pair(args, peers, steps):
    """Two one-thread `f64` runs of `steps` steps at once, pinned on CPUs 0 and 1: each
    vCPU's own rate (cell-updates/s)."""
    _, binary = args.cardiomech[0]
    wait_idle()
    procs = []
    for cpu in (0, 1):
        cmd, _ = peers.cardiomech(binary, 1, steps, "f64", "auto",
                                  os.path.join(args.out, f"pinned_{cpu}"))
        procs.append(subprocess.Popen(["taskset", "-c", str(cpu)] + cmd,
                                      stdout=subprocess.PIPE, text=True))
    return [rate_of(json_line(p.communicate()[0]), args.n * args.n * steps) for p in procs]


def balance(rates):
    """The slower vCPU's rate over the faster's."""
    return min(rates) / max(rates)


def wait_quiet(args, peers, log):
    """With `--quiet B`: waits (up to `--quiet-tries` short pinned pairs, 5 s apart) until
    the two vCPUs run within B of each other; returns the last balance measured."""
    if args.quiet is None:
        return None
    steps = max(args.steps // 10, 1000)
    for attempt in range(1, args.quiet_tries + 1):
        rates = pinned_pair(args, peers, steps)
        log(dict(kind="quiet check", attempt=attempt, cpu0=rates[0], cpu1=rates[1]))
        if balance(rates) >= args.quiet:
            break
        time.sleep(5)
    return round(balance(rates), 3)


def pinned_pairs(args, peers, log):
    """Two one-thread runs at once, pinned on CPUs 0 and 1: each vCPU's own speed."""
    rows = []
    name, _ = args.cardiomech[0]
    for r in range(1, args.rounds + 1):
        rates = pinned_pair(args, peers, args.steps)
        row = dict(kind="pinned", label=f"{name} f64 auto", round=r, cpu0=rates[0],
                   cpu1=rates[1])
        log(row)
        rows.append(row)
    return rows


def processes(args, peers, log):
    """The whole `init` against numba's 30 000 steps on as many threads as the machine
    has (`init` and `run` use them all); `run` against `init`."""
    rows = []
    threads = os.cpu_count()
    for r in range(1, args.rounds + 1):
        cmd, env = peers.numba(threads, 30000)
        stdout, _, foreign, _ = measure(cmd, env)
        numba_s = json_line(stdout)["seconds"]
        row = dict(kind="processes", round=r, threads=threads, numba_steps_s=numba_s,
                   foreign_numba=foreign)
        # the binaries in alternating order, so that a drift of the VM within a round
        # does not always fall on the same one
        order = args.cardiomech if r % 2 else args.cardiomech[::-1]
        for name, binary in order:
            init_dir = os.path.join(args.out, f"init_{name}")
            _, init_wall, f_init, _ = measure([binary, "init", "--out", init_dir])
            run_dir = os.path.join(args.out, f"run_{name}")
            _, run_wall, f_run, _ = measure([binary, "run", "--beta", "0.15", "--gs", "0.15",
                                             "--fresh", "--init", init_dir, "--out", run_dir])
            row[name] = dict(init_s=round(init_wall, 3), run_s=round(run_wall, 3),
                             foreign_init=f_init, foreign_run=f_run, **run_electrics(run_dir))
        log(row)
        rows.append(row)
    return rows


def run_electrics(run_dir):
    """A coupled run's electrics: its `timings` (s) and wall seconds per cell and step."""
    with open(os.path.join(run_dir, "summary.json")) as f:
        summary = json.load(f)
    with open(os.path.join(run_dir, "config.toml"), "rb") as f:
        config = tomllib.load(f)
    grid, coupling = config["tissue"]["grid"], config["coupling"]
    steps = summary["intervals"] * coupling["mechanics_interval"]
    electrics = summary["timings"]["electrics"]
    return dict(electrics_s=electrics,
                electrics_per_cell_step=electrics / (grid["nx"] * grid["ny"] * steps))


def divider_ceiling(args, cpu, log):
    """The divide/root unit's ceilings for the peers' and the `divide` kernel's divider
    work per cell (`peers/c/divider_ceiling.c`, AVX-512F only), on one thread."""
    if not cpu["avx512f"]:
        return None
    here = os.path.dirname(os.path.abspath(__file__))
    binary = os.path.join(args.out, "divider_ceiling")
    subprocess.check_call(["gcc", "-O3", "-march=native", "-fopenmp",
                           os.path.join(here, "c", "divider_ceiling.c"), "-o", binary])
    stdout, _, foreign, _ = measure([binary], dict(os.environ, OMP_NUM_THREADS="1"))
    row = dict(json_line(stdout), kind="ceiling", foreign_cores=foreign)
    log(row)
    return row


def span(values, fmt="{:.2f}"):
    lo, hi = min(values), max(values)
    return fmt.format(lo) if fmt.format(lo) == fmt.format(hi) else f"{fmt.format(lo)}–{fmt.format(hi)}"


def report_ceiling(ceiling, rigid):
    """The ceilings, and each one-thread configuration's share of its own ceiling."""
    peers = ceiling["peers_3div_1sqrt_cells_per_s"]
    divide = ceiling["divide_kernel_2div_1sqrt_cells_per_s"]
    divide32 = ceiling["divide_kernel_f32_2div_1sqrt_cells_per_s"]
    print("## The divider's ceiling (one thread, `peers/c/divider_ceiling.c`)\n")
    print(f"3 divides + 1 root per cell (the peers): {peers:.3e} cells/s; 2 divides + 1 root "
          f"(the `divide` kernel): {divide:.3e}; ratio **{divide / peers:.3f}**, what the "
          "`divide` kernel can gain over the peers when both are bound by this unit. "
          f"In `f32` (16 lanes): {divide32:.3e}, {divide32 / peers:.2f}x the peers' `f64` "
          "ceiling.\n")
    shares = {}
    for r in rigid:
        if r["threads"] != 1:
            continue
        if r["label"] in ("numba", "C/OpenMP"):
            own = peers
        elif r["kernel"] == "divide" and " f64 " in f" {r['label']} ":
            own = divide
        elif r["kernel"] == "divide" and " f32 " in f" {r['label']} ":
            own = divide32
        else:
            continue
        shares.setdefault(r["label"], []).append(r["rate"] / own)
    if shares:
        print("| one thread | share of its ceiling |\n|---|---|")
        for label, values in shares.items():
            print(f"| {label} | {span([100 * v for v in values], '{:.0f}')} % |")
        print()


def report(args, cpu, rigid, pinned, procs, ceiling=None, pairs=None, scaling=None):
    print(f"# cardiomech against the peers\n\nCPU: {cpu['model_name']} ({cpu['vendor']}, "
          f"family {cpu['family']}, model {cpu['model']}, {cpu['cpus']} CPUs, AVX-512F "
          f"{'yes' if cpu['avx512f'] else 'no'}); {args.n}², {args.steps} steps, "
          + ("" if args.no_rigid else f"{args.rounds} interleaved rounds, ")
          + (f"{args.pairs} adjacent pairs, " if args.pairs else "")
          + (f"{args.scaling} scaling pairs, " if args.scaling else "")
          + "rates in cell-updates/s.\n")
    for threads in args.threads:
        rows = [r for r in rigid if r["threads"] == threads]
        if not rows:
            continue
        print(f"## Rigid, {threads} thread(s)\n")
        balances = sorted({r["round"]: r["vcpu_balance"] for r in rows
                           if r.get("vcpu_balance") is not None}.items())
        if balances:
            print("vCPU balance before each round (`--quiet`): " + ", ".join(
                f"{b:.2f}" for _, b in balances) + "\n")
        print("| configuration | kernel | rate (median, range) | / numba per round | "
              "/ C per round | sum v against numba's | foreign cores (max) |\n"
              "|---|---|---|---|---|---|---|")
        by_round, sums = {}, {}
        for r in rows:
            by_round.setdefault(r["round"], {})[r["label"]] = r["rate"]
            sums.setdefault(r["round"], {})[r["label"]] = r["checksum_sum_v"]
        for label in dict.fromkeys(r["label"] for r in rows):
            mine = [r for r in rows if r["label"] == label]
            rates = [r["rate"] for r in mine]
            def vs(peer, mine=mine, label=label):
                return span([by_round[r["round"]][label] / by_round[r["round"]][peer]
                             for r in mine])
            agree = max(abs(sums[r["round"]][label] / sums[r["round"]]["numba"] - 1)
                        for r in mine)
            print(f"| {label} | {mine[0]['kernel'] or '–'} | {statistics.median(rates):.3e} "
                  f"({span(rates, '{:.2e}')}) | {vs('numba')} | {vs('C/OpenMP')} | "
                  f"{agree:.0e} | {max(r['foreign_cores'] for r in mine):.3f} |")
        print()
    if pairs:
        report_pairs(pairs)
    if scaling:
        report_scaling(scaling)
    if ceiling:
        report_ceiling(ceiling, rigid)
    if pinned:
        print("## The two vCPUs (one-thread runs pinned on CPUs 0 and 1 at once)\n")
        print("| round | CPU 0 | CPU 1 | slower / faster | sum |\n|---|---|---|---|---|")
        for p in pinned:
            lo, hi = sorted((p["cpu0"], p["cpu1"]))
            print(f"| {p['round']} | {p['cpu0']:.3e} | {p['cpu1']:.3e} | {lo / hi:.2f} | "
                  f"{p['cpu0'] + p['cpu1']:.3e} |")
        print("\nA sitting counts as quiet for the two-thread targets when the two vCPUs are "
              "within 5 % of each other in every round.\n")
    if procs:
        print("## Processes (whole wall time)\n")
        print("| round | numba 30 000 steps | " + " | ".join(
            f"{n} init | {n} run | {n} init / numba | {n} run / init" for n, _ in args.cardiomech)
            + " |\n|---|---|" + "---|---|---|---|" * len(args.cardiomech))
        for p in procs:
            cells = [f"{p[n]['init_s']:.2f} s | {p[n]['run_s']:.2f} s | "
                     f"{p[n]['init_s'] / p['numba_steps_s']:.2f} | "
                     f"{p[n]['run_s'] / p[n]['init_s']:.2f}" for n, _ in args.cardiomech]
            print(f"| {p['round']} | {p['numba_steps_s']:.2f} s | " + " | ".join(cells) + " |")
        print("\nTargets (issue 14): init / numba <= 1 (goal 1/1.5), run / init <= 1.5.\n")
        rigid_here = {(r["label"], r["round"]): r["rate"] for r in rigid
                      if r["threads"] == procs[0]["threads"]}
        print("The coupled run's electrics (`timings`) per cell and step against the rigid "
              f"`f64 auto` rounds on {procs[0]['threads']} threads, and the rest of the run "
              "over its electrics:\n")
        print("| round | " + " | ".join(
            f"{n} coupled step / rigid step | {n} (run - electrics) / electrics"
            for n, _ in args.cardiomech) + " |\n|---|" + "---|---|" * len(args.cardiomech))
        for p in procs:
            cells = []
            for n, _ in args.cardiomech:
                rate = rigid_here.get((f"{n} f64 auto", p["round"]))
                step = p[n]["electrics_per_cell_step"] * rate if rate else None
                cells.append(f"{step:.2f}" if step else "– (no rigid f64 auto round)")
                cells.append(f"{(p[n]['run_s'] - p[n]['electrics_s']) / p[n]['electrics_s']:.2f}")
            print(f"| {p['round']} | " + " | ".join(cells) + " |")
        print()


def main():
    global CELLS_TIMES_STEPS
    here = os.path.dirname(os.path.abspath(__file__))
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cardiomech", action="append", metavar="NAME=BINARY",
                   help="a cardiomech binary to measure (repeat to compare binaries); "
                        "default new=target/release/cardiomech")
    p.add_argument("--peers", default=os.path.join(here, "..", "..", "shared", "peers"),
                   help="the directory of ap2d_numba.py and c/ap2d_omp.c")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--threads", type=int, nargs="+", default=[2])
    p.add_argument("--precisions", nargs="+", default=["f64", "f32"], choices=["f64", "f32"])
    p.add_argument("--kernels", nargs="+", default=["auto"],
                   choices=["auto", "divide", "division-free"])
    p.add_argument("--n", type=int, default=200)
    p.add_argument("--steps", type=int, default=30000)
    p.add_argument("--pinned", action="store_true", help="measure the vCPUs' own speeds")
    p.add_argument("--quiet", type=float, metavar="B",
                   help="before each two-thread round, wait until short pinned pairs show "
                        "the two vCPUs within B (e.g. 0.95) of each other")
    p.add_argument("--quiet-tries", type=int, default=12, metavar="N",
                   help="pinned pairs to try before running the round anyway (default 12)")
    p.add_argument("--ceiling", action="store_true",
                   help="measure the divide/root unit's ceiling for each scheme (AVX-512F)")
    p.add_argument("--processes", action="store_true", help="time init and run processes")
    p.add_argument("--no-rigid", action="store_true", help="skip the rigid rounds")
    p.add_argument("--pairs", type=int, default=0, metavar="N",
                   help="also run N adjacent pairs of numba and each cardiomech "
                        "configuration (alternating order) and report the ratios' median")
    p.add_argument("--scaling", type=int, default=0, metavar="N",
                   help="also run N adjacent pairs of a one-thread run and a run on all "
                        "CPUs of numba and of each cardiomech configuration (alternating "
                        "order) and report the speed-ups' median")
    p.add_argument("--out", default="compare-out")
    args = p.parse_args()
    if args.rounds < 1 or args.n < 4 or args.steps < 1 or min(args.threads) < 1:
        p.error("--rounds, --steps and --threads must be >= 1 and --n >= 4")
    if args.quiet is not None and not 0 < args.quiet <= 1:
        p.error(f"--quiet {args.quiet}: expected a balance in (0, 1]")
    if args.pairs < 0:
        p.error(f"--pairs {args.pairs}: expected >= 0")
    if args.scaling < 0:
        p.error(f"--scaling {args.scaling}: expected >= 0")
    if args.scaling and os.cpu_count() < 2:
        p.error("--scaling: this machine has one CPU")
    if args.quiet_tries < 1:
        p.error(f"--quiet-tries {args.quiet_tries}: expected >= 1")
    specs = args.cardiomech or [f"new={os.path.join(here, '..', 'target', 'release', 'cardiomech')}"]
    args.cardiomech = []
    for spec in specs:
        name, sep, binary = spec.partition("=")
        if not sep or not name or not os.access(binary, os.X_OK):
            p.error(f"--cardiomech {spec}: expected NAME=BINARY with an executable BINARY")
        args.cardiomech.append((name, os.path.abspath(binary)))
    if not os.path.exists(os.path.join(args.peers, "ap2d_numba.py")):
        p.error(f"--peers {args.peers}: no ap2d_numba.py there")
    CELLS_TIMES_STEPS = args.n * args.n * args.steps
    os.makedirs(args.out, exist_ok=True)
    cpu = cpu_identity()
    runs = open(os.path.join(args.out, "runs.jsonl"), "a")

    def log(row):
        row = dict(row, cpu=cpu)
        runs.write(json.dumps(row) + "\n")
        runs.flush()
        print(json.dumps({k: v for k, v in row.items() if k != "cpu"}), file=sys.stderr)

    peers = Peers(os.path.abspath(args.peers), args.out, args.n)
    rigid = [] if args.no_rigid else rigid_rounds(args, peers, log)
    pairs = adjacent_pairs(args, peers, log) if args.pairs else []
    scaling = scaling_pairs(args, peers, log) if args.scaling else []
    pinned = pinned_pairs(args, peers, log) if args.pinned else []
    ceiling = divider_ceiling(args, cpu, log) if args.ceiling else None
    procs = processes(args, peers, log) if args.processes else []
    report(args, cpu, rigid, pinned, procs, ceiling, pairs, scaling)


if __name__ == "__main__":
    main()
