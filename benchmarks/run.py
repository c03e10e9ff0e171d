"""Speed benchmarks: wall time per simulated second, medians of repeated runs, one process.

Run with ``make bench``.  The machine is shared and noisy, so every figure is the median
of several repeats and the comparisons are ratios measured in the same run.

Jobs (1 s of simulated time at 20 kHz PWM unless said otherwise):

* open loop six-step, duty 0.6, load 0.02 N m (continuous conduction), switching and
  average fidelity, one candidate on one core and a batch of 10 on both cores;
* open loop FOC, vq = 5 V, switching;
* the same averaged six-step model through python-control (``input_output_response`` on
  the ``nlsys`` of :mod:`bldc_course.linear`) and through ``scipy.integrate.solve_ivp``;
* import plus first simulation with a warm numba cache, in a fresh interpreter;
* closed loop (cascaded position control on the default trajectory), when available;
* the compiled kernel alone on the arrays of some of these jobs (minimum of the repeats);
* one closed-loop call as a widget makes it: p50 and p90 of 30 calls on a quiet machine
  and with the other core kept busy by a spinning process;
* the first run's compilation: import and one closed loop of each scheme with an empty
  numba cache, in a fresh interpreter;
* lecture 4's speed-PI panel: the redraw after a slider move (ms, median and 90th
  percentile over ``BENCH_REDRAW_MOVES`` moves, split as the panel's ``timing`` has it);
* the tuning dashboard (``make app``) in a browser: from a key press on a slider handle to
  the new figure in the page (ms, median and 90th percentile over ``BENCH_REDRAW_MOVES``
  moves; Voila and the system's Chromium driven by Playwright);
* a study's throughput (runs per minute) on a Dask LocalCluster of 1 and of 2 worker
  processes, the same ``BENCH_STUDY_SEEDS`` x 2 schemes runs of ``BENCH_STUDY_BUDGET``.

``--only NAME`` runs only the jobs whose function name contains NAME (``--only study``).

Timing lives here and only here: no test and no notebook cell asserts on elapsed time.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import statistics
import subprocess
import sys
import time

import numba
import numpy as np

from bldc_course.simulate import run_open_loop

REPEATS = int(os.environ.get("BENCH_REPEATS", "15"))
REDRAW_MOVES = int(os.environ.get("BENCH_REDRAW_MOVES", "20"))
OPEN = dict(duty=0.6, load_torque=0.02, dt_out=1e-4)


def median_time(fn, repeats=REPEATS):
    fn()  # warm-up (compilation, caches)
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def per_sim_second(seconds, duration, n=1):
    """ms of wall time per simulated second per candidate."""
    return 1e3 * seconds / duration / n


def bench_open_loop(results):
    numba.set_num_threads(1)
    dur = 1.0
    t = median_time(lambda: run_open_loop("six-step", duration=dur, **OPEN))
    results["six-step switching, 1 cand, 1 core"] = per_sim_second(t, dur)
    t = median_time(lambda: run_open_loop("six-step", duration=dur, inverter="average", **OPEN))
    results["six-step average, 1 cand, 1 core"] = per_sim_second(t, dur)
    kw = dict(v_dq=(0.0, 5.0), load_torque=0.02, dt_out=1e-4)
    t = median_time(lambda: run_open_loop("foc", duration=dur, **kw))
    results["FOC switching, 1 cand, 1 core"] = per_sim_second(t, dur)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    duties = np.linspace(0.5, 0.7, 10)
    batch = dict(OPEN, duty=duties)
    t = median_time(lambda: run_open_loop("six-step", duration=dur, **batch))
    results["six-step switching, batch 10, all cores"] = per_sim_second(t, dur, 10)
    t = median_time(lambda: run_open_loop("six-step", duration=dur, inverter="average", **batch))
    results["six-step average, batch 10, all cores"] = per_sim_second(t, dur, 10)


def min_time(fn, repeats=REPEATS):
    """Shortest of the repeats: for the kernel alone, the figure least disturbed by the
    other tenants of a shared machine (the kernel does the same work every time)."""
    fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return min(ts)


def bench_kernel_only(results):
    """The compiled kernel alone, one candidate on one core: the arrays of a real call
    are captured once and the kernel is timed on them, without the Python around it."""
    import bldc_course.kernel as K
    from bldc_course.simulate import default_trajectory, simulate

    numba.set_num_threads(1)
    jobs = {
        "six-step switching": lambda: run_open_loop("six-step", duration=1.0, **OPEN),
        "six-step average": lambda: run_open_loop(
            "six-step", duration=1.0, inverter="average", **OPEN
        ),
        "closed loop six-step": lambda: simulate("six-step", trajectory=default_trajectory()),
        "closed loop foc": lambda: simulate("foc", trajectory=default_trajectory()),
    }
    simulate_module = sys.modules["bldc_course.simulate"]  # (the name is the function)
    run_kernel = simulate_module.run_kernel
    for name, job in jobs.items():
        # the kernel's arrays of one real call, captured where simulate hands them over
        captured = []
        simulate_module.run_kernel = lambda *a, _c=captured: (_c.append(a), run_kernel(*a))[1]
        try:
            job()
        finally:
            simulate_module.run_kernel = run_kernel
        P, cpar, gains, TL, ref, n_out = captured[0][:6]
        out, en, st = np.empty((K.N_CH, n_out)), np.zeros(K.N_E), np.zeros(K.N_S)
        g = np.ascontiguousarray(np.atleast_2d(gains))[0]
        dur = TL.shape[0] * P[K.P_T]
        t = min_time(lambda P=P, c=cpar, g=g, TL=TL, r=ref, o=out, e=en, s=st: K.run_one(
            P, c, g, TL, r, o, e, s))  # fmt: skip
        results[f"kernel only: {name}, 1 cand, 1 core (min)"] = per_sim_second(t, dur)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)


def bench_reference_tools(results):
    """The same averaged six-step job through python-control and scipy."""
    import control as ct
    from scipy.integrate import solve_ivp

    from bldc_course.linear import plant_params, six_step_nlsys, six_step_rhs

    dur = 1.0
    t_eval = np.arange(0.0, dur, 1e-4)
    sys_ = six_step_nlsys()
    U = np.vstack([np.full_like(t_eval, 0.6), np.full_like(t_eval, 0.02)])
    t = median_time(lambda: ct.input_output_response(sys_, t_eval, U, X0=[0, 0, 0]), repeats=3)
    results["python-control input_output_response (average model)"] = per_sim_second(t, dur)
    from bldc_course.params import DrivePars, MotorPars

    params = plant_params(MotorPars(), DrivePars())

    def rhs(tt, x):
        return six_step_rhs(tt, x, [0.6, 0.02], params)

    t = median_time(lambda: solve_ivp(rhs, (0, dur), [0, 0, 0], t_eval=t_eval), repeats=3)
    results["scipy solve_ivp RK45 (average model)"] = per_sim_second(t, dur)


def bench_startup(results):
    code = (
        "import time; t0 = time.perf_counter();"
        "from bldc_course.simulate import run_open_loop;"
        "run_open_loop('six-step', duty=0.6, duration=0.01);"
        "print(time.perf_counter() - t0)"
    )
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)  # warm
    ts = []
    for _ in range(3):
        out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
        ts.append(float(out.stdout.decode().split()[-1]))
    results["import + first simulation, warm cache (s)"] = statistics.median(ts)


def bench_closed_loop(results):
    try:
        from bldc_course.simulate import simulate
    except ImportError:
        return
    from bldc_course.simulate import default_trajectory

    traj = default_trajectory()
    dur = traj.duration
    numba.set_num_threads(1)
    from bldc_course.simulate import ClosedLoop

    for scheme in ("six-step", "foc"):
        t = median_time(lambda s=scheme: simulate(s, trajectory=traj), repeats=REPEATS)
        results[f"closed loop {scheme} switching, 1 cand, 1 core"] = per_sim_second(t, dur)
        run = ClosedLoop(scheme, trajectory=traj)  # the setting prepared once, as tuning does
        t = median_time(run.run, repeats=REPEATS)
        results[f"closed loop {scheme}, prepared run's .run(), 1 cand, 1 core"] = per_sim_second(
            t, dur
        )
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    for scheme in ("six-step", "foc"):
        from bldc_course.defaults import default_gains

        g = np.repeat(np.atleast_2d(default_gains(scheme)["position"]), 10, axis=0)
        g = g * np.linspace(0.8, 1.2, 10)[:, None]
        t10 = median_time(lambda s=scheme, g=g: simulate(s, position_gains=g, trajectory=traj))
        t1 = median_time(lambda s=scheme, g=g: [simulate(s, position_gains=r) for r in g])
        results[f"closed loop {scheme}, batch 10, all cores"] = per_sim_second(t10, dur, 10)
        results[f"closed loop {scheme}, batch speed-up vs 10 single calls"] = t1 / t10


def _spinner():
    """A process that keeps one core busy (a stand-in for another tenant or a browser)."""
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def bench_single_call(results, calls=30):
    """One closed-loop six-step call (the default 0.6 s trajectory, one candidate, the
    threads numba would use), as a widget or a student's cell makes it: p50 and p90 of
    ``calls`` calls (ms per call) on a quiet machine and with the other core kept busy by
    a spinning process, and the ratio of the busy p50 to the quiet p50."""
    from bldc_course.simulate import default_trajectory, simulate

    traj = default_trajectory()
    simulate("six-step", trajectory=traj)  # warm

    def sample():
        ts = []
        for _ in range(calls):
            t0 = time.perf_counter()
            simulate("six-step", trajectory=traj)
            ts.append(1e3 * (time.perf_counter() - t0))
        return float(np.percentile(ts, 50)), float(np.percentile(ts, 90))

    quiet = sample()
    spin = _spinner()
    try:
        time.sleep(0.2)
        busy = sample()
    finally:
        spin.kill()
        spin.wait()
    for label, (p50, p90) in (("quiet", quiet), ("other core busy", busy)):
        results[f"single closed-loop six-step call, {label}, p50 (ms)"] = p50
        results[f"single closed-loop six-step call, {label}, p90 / p50"] = p90 / p50
    results["single closed-loop six-step call, busy p50 / quiet p50"] = busy[0] / quiet[0]


def bench_compile(results):
    """First run in a fresh environment: import and one closed-loop simulation of each
    scheme with an empty numba cache (the compilation a student's first cell pays),
    then the same with the cache it left (s)."""
    import tempfile

    code = (
        "import time; t0 = time.perf_counter();"
        "from bldc_course.simulate import simulate;"
        "simulate('six-step', duration=0.05); simulate('foc', duration=0.05);"
        "print(time.perf_counter() - t0)"
    )
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, BLDC_COURSE_CACHE=cache)
        for label in ("empty numba cache", "warm numba cache"):
            out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                                 env=env)  # fmt: skip
            results[f"import + first closed loop of each scheme, {label} (s)"] = float(
                out.stdout.decode().split()[-1]
            )


def bench_widget_redraw(results, moves=REDRAW_MOVES):
    """Lecture 4's speed-PI panel (six-step, the shipped gains as its preset): ``moves``
    programmatic slider moves (``set_gains``, kp by factors 1/1.5 to 1.5), each one
    simulation of the 60 ms stage-1 scenario on the switching model, the linear loop's
    margins and prediction, and the figure.  Median and 90th percentile (ms) of the
    panel's ``timing`` parts; the first draw (a warm-up) is not counted."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    from bldc_course import widgets
    from bldc_course.defaults import default_gains

    g0 = np.array(default_gains("six-step")["speed"])
    sink = io.StringIO()  # outside a kernel, display() prints the figure's repr
    with contextlib.redirect_stdout(sink):
        panel = widgets.speed_pi_panel("six-step", presets={"shipped": g0})
        factors = np.exp(np.linspace(-np.log(1.5), np.log(1.5), moves))
        parts = {k: [] for k in ("total_s", "simulate_s", "linear_s", "plot_s")}
        for f in np.concatenate([factors[0::2], factors[1::2][::-1]]):  # no move twice
            panel.set_gains(g0 * np.array([f, 1.0]))
            for k, v in parts.items():
                v.append(1e3 * panel.timing[k])
    for name, q in (("median", 50), ("p90", 90)):
        results[f"speed-PI panel redraw, six-step, {name} of {moves} moves (ms)"] = {
            k[:-2]: float(np.percentile(v, q)) for k, v in parts.items()
        }


#: A figure redrawn in the page: its image's (blob) address changed, the new image loaded.
_NEW_IMAGE = """([sel, old]) => { const i = document.querySelector(sel);
    return i !== null && i.src !== old && i.complete && i.naturalWidth > 0; }"""


def bench_browser_redraw(results, moves=REDRAW_MOVES):
    """The dashboard under Voila in Chromium (Playwright): ``moves`` key presses on the
    kd slider's handle, End and Home in turn (each a new simulation, never the same
    figure twice in a row), each timed from the press to the new figure loaded in the
    page. The fronts are the lectures' saved runs when there are any
    (``BLDC_COURSE_RESULTS``, default ``notebooks/results``). Median and 90th
    percentile (ms); skipped (a note in the table) without Chromium."""
    import shutil
    import signal
    import socket
    import tempfile
    import urllib.request
    from pathlib import Path

    import jupytext

    key = f"dashboard redraw in the browser, {{}} of {moves} moves (ms)"
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        results[key.format("median")] = "skipped: no chromium (make test installs it)"
        return
    from playwright.sync_api import sync_playwright

    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as top, socket.socket() as sock:
        nb = Path(top) / "dashboard.ipynb"
        jupytext.write(jupytext.read(root / "app" / "dashboard.py"), nb)
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
        sock.close()
        saved = os.environ.get("BLDC_COURSE_RESULTS") or str(root / "notebooks" / "results")
        env = {**os.environ, "PYTHONPATH": str(root), "BLDC_COURSE_RESULTS": saved}
        proc = subprocess.Popen(
            [sys.executable, "-m", "voila", str(nb), "--no-browser", f"--port={port}",
             "--Voila.ip=127.0.0.1", "--Voila.port_retries=0"],
            cwd=top, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True,
        )  # fmt: skip
        try:
            url = f"http://127.0.0.1:{port}/"
            deadline = time.monotonic() + 120
            while True:
                try:
                    urllib.request.urlopen(url, timeout=5).close()
                    break
                except OSError:
                    if time.monotonic() > deadline or proc.poll() is not None:
                        raise RuntimeError("bench: the dashboard's Voila did not start") from None
                    time.sleep(0.5)
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
                page = browser.new_page(viewport={"width": 1400, "height": 1000})
                page.set_default_timeout(60_000)
                page.goto(url, timeout=240_000)
                page.wait_for_function(_NEW_IMAGE, arg=["img.bldc-figure", ""], timeout=240_000)
                fig = page.locator("img.bldc-figure")
                handle = page.locator(".bldc-slider-kd .noUi-handle")
                ts = []
                for k in range(moves + 1):  # the first move is a warm-up
                    old = fig.get_attribute("src")
                    t0 = time.perf_counter()
                    handle.press("End" if k % 2 == 0 else "Home")
                    page.wait_for_function(_NEW_IMAGE, arg=["img.bldc-figure", old])
                    ts.append(1e3 * (time.perf_counter() - t0))
                browser.close()
        finally:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(30)
    for name, q in (("median", 50), ("p90", 90)):
        results[key.format(name)] = float(np.percentile(ts[1:], q))


TARGETS = {
    "six-step switching, 1 cand, 1 core": "<= 3",
    "six-step average, 1 cand, 1 core": "<= 1",
    "six-step switching, batch 10, all cores": "<= 1.5",
    "import + first simulation, warm cache (s)": "< 2 s",
    "closed loop six-step switching, 1 cand, 1 core": "<= 3",
    "closed loop foc switching, 1 cand, 1 core": "<= 6",
    "closed loop six-step, batch speed-up vs 10 single calls": ">= 1.7",
    "single closed-loop six-step call, busy p50 / quiet p50": "<= 1.3",
    "single closed-loop six-step call, quiet, p90 / p50": "<= 1.3",
    "single closed-loop six-step call, other core busy, p90 / p50": "<= 1.3",
    "closed loop foc, batch speed-up vs 10 single calls": ">= 1.7",
    "NSGA-II six-step + FOC, pop 10, 30 gen (s)": "< 20 s",
    f"speed-PI panel redraw, six-step, p90 of {REDRAW_MOVES} moves (ms)": "< 1000 ms",
    "study, 2 workers vs 1, speed-up": ">= 1.8",
    f"dashboard redraw in the browser, median of {REDRAW_MOVES} moves (ms)": "< 300 ms",
}


def figure(k, v):
    """A result as the table shows it: a number with its unit, or a redraw's parts (ms)."""
    if isinstance(v, str):
        return v
    if isinstance(v, dict):
        rest = " / ".join(f"{p} {x:.0f}" for p, x in v.items() if p != "total")
        return f"{v['total']:.0f} ({rest})"
    unit = "" if ("(s)" in k or "(ms)" in k or "speed-up" in k or " / " in k) else " ms/s"
    return f"{v:.3g}{unit}"


def bench_tuning(results):
    """Both schemes at the paper's settings: pop 10, 30 generations, default trajectory."""
    from bldc_course.defaults import default_position_bounds
    from bldc_course.tuning import make_evaluator, tune

    t0 = time.perf_counter()
    for scheme in ("six-step", "foc"):
        tune(make_evaluator(scheme), default_position_bounds(scheme), pop_size=10, n_gen=30,
             seed=0, progress=False)  # fmt: skip
    results["NSGA-II six-step + FOC, pop 10, 30 gen (s)"] = time.perf_counter() - t0


#: The study-throughput job: seeds x both schemes, pop x gen, the default reference.
STUDY_SEEDS = int(os.environ.get("BENCH_STUDY_SEEDS", "6"))
STUDY_BUDGET = [int(v) for v in os.environ.get("BENCH_STUDY_BUDGET", "10,30").split(",")]


def _warm_worker():
    """On a worker: import the package and load the compiled kernel (one short run)."""
    from bldc_course.simulate import simulate

    simulate("foc", duration=0.05)


def bench_study(results):
    """Study throughput (runs per minute) on a LocalCluster of 1 and of 2 worker processes
    (one thread each), the same spec; the cluster is started and its workers have loaded
    the compiled kernel before the clock starts, so the figure is the study's own."""
    import tempfile

    from distributed import Client, LocalCluster

    from bldc_course.study import run_study

    spec = {"name": "bench", "seeds": list(range(STUDY_SEEDS)), "schemes": ["six-step", "foc"],
            "readings": ["band"], "references": ["steps"], "budgets": [STUDY_BUDGET]}  # fmt: skip
    n_runs = 2 * STUDY_SEEDS
    rate = {}
    for n in (1, 2):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None, env={"NUMBA_NUM_THREADS": "1"})  # fmt: skip
        client = Client(cluster)
        try:
            client.run(_warm_worker)
            with tempfile.TemporaryDirectory() as out:
                t0 = time.perf_counter()
                run_study(spec, out, client=client, progress=False)
                rate[n] = 60.0 * n_runs / (time.perf_counter() - t0)
        finally:
            client.close()
            cluster.close()
        results[f"study, {n} worker{'s' if n > 1 else ''}, {n_runs} runs of "
                f"{STUDY_BUDGET[0]} x {STUDY_BUDGET[1]} (runs / min)"] = rate[n]  # fmt: skip
    results["study, 2 workers vs 1, speed-up"] = rate[2] / rate[1]


def write_readme(results, path="README.md"):
    """Replace the table between the bench markers of the README with these figures."""
    rows = ["| job | figure | target |", "|---|---|---|"]
    for k, v in results.items():
        rows.append(f"| {k} | {figure(k, v)} | {TARGETS.get(k, '')} |")
    stamp = time.strftime("%Y-%m-%d")
    text = open(path).read()
    a = text.index("<!-- bench -->") + len("<!-- bench -->")
    b = text.index("<!-- /bench -->")
    table = (
        f"\n_Measured {stamp}, `make bench` (ms/s = ms of wall time per simulated second "
        "per candidate)._\n\n" + "\n".join(rows) + "\n"
    )
    open(path, "w").write(text[:a] + table + text[b:])


def main():
    results = {}
    jobs = [bench_open_loop, bench_kernel_only, bench_reference_tools, bench_startup,
            bench_closed_loop, bench_single_call, bench_tuning, bench_widget_redraw,
            bench_browser_redraw, bench_compile, bench_study]  # fmt: skip
    if "--only" in sys.argv:  # --only NAME: the jobs whose function name contains NAME
        name = sys.argv[sys.argv.index("--only") + 1]
        jobs = [j for j in jobs if name in j.__name__]
    for job in jobs:
        job(results)
    ref = results.get("six-step average, 1 cand, 1 core", math.nan)
    print(f"{'job':62s} {'ms per simulated s':>20s}")
    for k, v in results.items():
        if isinstance(v, (dict, str)):
            print(f"{k:62s} {figure(k, v):>20s}")
        elif "(s)" in k or "(ms)" in k or "speed-up" in k or " / " in k:
            print(f"{k:62s} {v:20.3g}")
        else:
            print(f"{k:62s} {v:20.3g}   ({v / ref:6.1f} x our average model)")
    if "--readme" in sys.argv and "--only" not in sys.argv:  # a part would replace the whole
        write_readme(results)
    for arg in sys.argv[1:]:
        if arg.endswith(".json"):
            with open(arg, "w") as f:
                json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
