"""The command line's parser: every command, its options and their one-line checks (cli.py runs them)."""
from __future__ import annotations

import argparse

from dftc import __version__
from dftc.io.scenario import SHIPPED
from dftc.io.textio import one_line


EXIT_DIVERGED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
EXIT_COMPONENT = 3        # a user component's step does not compile (or, under --debug, raised)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {one_line(message)}\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="dftc", description=(
        "Decentralized fault-tolerant control of modular robot manipulators: each joint runs a "
        "sliding-mode observer that estimates its actuator fault and a dual closed-loop integral "
        "sliding-mode controller that compensates it (Zhao, Li, Liu, Li, PLoS ONE 2015)."))
    p.add_argument("--version", action="version", version=f"dftc {__version__}")
    p.add_argument("--plugin", action="append", default=[], metavar="MODULE_OR_FILE",
                   help="import a module (or a .py file) that registers components; repeatable")
    p.add_argument("--debug", action="store_true", help="run the loop uncompiled (plain Python, as DFTC_DEBUG=1 "
                   "does), so that an error in a component's step names its own line; slow")
    p.add_argument("--verbose", action="store_true", help="with a component's error, its full traceback too")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    r = sub.add_parser("run", help="run one or more scenario files", description=(
        "Run scenario TOML files. Writes DIR/<scenario name>/metrics.json, trace.npz and figures, and prints "
        "each run's per-joint table (tracking RMSE before and after the onset, estimate NRMSE, detection delay, "
        "first alarm). Several files run as parallel batches, one per arm and time grid (the robot model, the "
        "networks, dt, duration, control_period, record_every, max_samples), one batch after the other."))
    r.add_argument("scenario", nargs="+",
                   help="scenario file (.toml), or the name of a shipped one (" + ", ".join(SHIPPED) + ")")
    r.add_argument("--threads", type=int, default=None, help="cores for a batch (default: all)")
    r.add_argument("--out", default="out", help="output folder (default: out)")
    r.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    r.add_argument("--quiet", action="store_true", help="no per-joint table")
    r.add_argument("--no-detection", action="store_true",
                   help="skip fault detection (by default each run with faults also runs its fault-free twin, "
                        "which sets the detection thresholds; metrics.json then holds 'detection')")
    rp = sub.add_parser("reproduce", help="run the paper's two configurations and write report.md", description=(
        "Run the shipped scenarios paper_config_a and paper_config_b, their fault-free twins and a "
        "step-halving check; write figures, metrics and DIR/report.md."))
    rp.add_argument("--out", default="out", help="output folder (default: out)")
    rp.add_argument("--docs", default=None, help="also write REPRODUCTION.md and figures/ into this folder")
    rp.add_argument("--no-step-check", action="store_true", help="skip the dt-halving check")
    rp.add_argument("--record-every", type=int, default=None, metavar="N",
                    help="record every N-th control sample in trace.npz and the figures (default 10: 1 ms; "
                         "1 keeps every sample); the metrics are those of every sample either way")
    c = sub.add_parser("configurations", help="the paper's parameters on every shipped arm (2-7 joints)",
                       description=("Run every shipped chain scenario with the paper's controller parameters "
                                    "unchanged and a fault on a middle joint; write DIR/CONFIGURATIONS.md."))
    c.add_argument("--out", default="out/configurations", help="output folder (default: out/configurations)")
    c.add_argument("--docs", default=None, help="also write CONFIGURATIONS.md and figures/ into this folder")
    cp = sub.add_parser("compare", help="every controller, gain regime and observer level on one scenario",
                        description=(
        "Run the scenario's 35 variants (dftc and dftc_nocomp in the paper and practical gain regimes, "
        "pid, computed_torque, smc; each at the observer levels local, torque_sensor, model_based, momentum, "
        "truth), each with its fault-free twin; write DIR/comparison.csv, comparison.json and comparison.png."))
    cp.add_argument("scenario", help="scenario file (.toml), or the name of a shipped one (" + ", ".join(SHIPPED) + ")")
    cp.add_argument("--out", default="out/compare", help="output folder (default: out/compare)")
    cp.add_argument("--threads", type=int, default=None, help="cores (default: all)")
    ev = sub.add_parser("evaluate", help="compare on the paper's and the library-fault scenarios; EVALUATION.md",
                        description=(
        "Run dftc compare on paper_config_a, paper_config_b and the shipped library-fault scenarios; "
        "write DIR/<scenario>/ and DIR/EVALUATION.md."))
    ev.add_argument("--out", default="out/evaluation", help="output folder (default: out/evaluation)")
    ev.add_argument("--docs", default=None, help="also write EVALUATION.md and figures/evaluation/ into this folder")
    ev.add_argument("--threads", type=int, default=None, help="cores (default: all)")
    rb = sub.add_parser("robustness", help="every observer level and controller under the realistic preset; "
                        "ROBUSTNESS.md", description=(
        "Run the paper's and the library faults under the realistic preset (model mismatch, payload, "
        "sensors, actuators, a 1 kHz bus) over many seeds, each judged against its own fault-free "
        "calibration runs; false alarms per hour, the RBF networks on and off, noise and mismatch "
        "sweeps, the study gains against the tuned ones; write DIR/robustness.json."))
    rb.add_argument("--out", default="out/robustness", help="output folder (default: out/robustness)")
    rb.add_argument("--docs", default=None, help="also write ROBUSTNESS.md and figures/ into this folder")
    rb.add_argument("--threads", type=int, default=None, help="cores (default: all)")
    rb.add_argument("--seeds", type=_seeds, default=20, help="seeds per variant (default: 20)")
    rb.add_argument("--tuned", default=None, metavar="DIR", help="the tuned gains' folder of <arm>__<controller>__"
                    "<observer>.toml files (default: the shipped ones, written by make tuning)")
    cg = sub.add_parser("campaign", help="a fault campaign on Dask: FILE --out DIR (or: campaign replay DIR RUN)",
                        description=(
        "Run a campaign file (or a shipped campaign: " + ", ".join(_shipped_campaigns()) + "): every run of its "
        "grid or random samples, in chunks on a Dask LocalCluster (or --scheduler), written to DIR as a "
        "Parquet dataset (runs/, joints/, timing/) chunk by chunk, then DIR/summary.json, report.md and "
        "figures/. Rerunning the same command after an interruption runs only what is missing. "
        "`dftc campaign replay DIR RUN` re-runs one run and checks its row."))
    cg.add_argument("campaign", help="campaign file (.toml) or a shipped campaign's name")
    _cluster_options(cg, "campaign")
    cg.add_argument("--keep-traces", type=_run_ids, default=frozenset(), metavar="IDS",
                    help="keep trace.npz and metrics.json of these run ids (e.g. 0,5,10-20) in DIR/traces/")
    cg.add_argument("--docs", default=None, help="also write CAMPAIGNS.md and figures/campaign/ into this folder")
    cg.add_argument("--quiet", action="store_true", help="no progress bar (it is drawn only on a terminal)")
    tu = sub.add_parser("tune", help="tune gains with Optuna on Dask: FILE --out DIR (or: tune replay DIR TRIAL)",
                        description=(
        "Run a tuning file (or a shipped one: " + ", ".join(_shipped_tunings()) + "): generations of trials "
        "proposed by Optuna (TPE, CMA-ES, NSGA-II or random, seeded), each trial a campaign of the evaluation set "
        "on a Dask LocalCluster (or --scheduler), then the best trial (or the Pareto front) and the file's own "
        "gains on the held-out set; write DIR/report.md, results.json, best.toml and figures/. Rerunning the "
        "same command after an interruption runs only what is missing. `dftc tune replay DIR TRIAL` re-runs "
        "one trial and checks its rows."))
    tu.add_argument("tuning", help="tuning file (.toml) or a shipped tuning's name")
    _cluster_options(tu, "tune")
    tu.add_argument("--quiet", action="store_true", help="no progress bar and no line per generation")
    tg = sub.add_parser("tuning", help="tune every controller with every observer level on A and B; TUNING.md",
                        description=(
        "Tune every controller with every observer level on configurations A and B under the realistic preset, "
        "with the same budget for each (dftc tune on one LocalCluster), and judge the paper's, the study's and "
        "the tuned gains on held-out seeds and faults; write DIR/tuning.json (with --docs: TUNING.md and "
        "src/dftc/tuned/<variant>.toml). Rerunning resumes every tune where it stopped."))
    tg.add_argument("--out", default="out/tuning", help="output folder (default: out/tuning)")
    tg.add_argument("--docs", default=None, help="also write TUNING.md into this folder and the tuned files into "
                    "the package (src/dftc/tuned/)")
    tg.add_argument("--trials", type=_positive, default=None, help="trials per variant (default: 24)")
    tg.add_argument("--workers", type=_positive, default=None, help="worker processes (default: one per core)")
    tg.add_argument("--only", nargs="+", default=None, metavar="VARIANT",
                    help="only these variants (arm__controller__observer)")
    tg.add_argument("--rank", action="store_true", help="instead: do 3 s runs rank trials as 20 s runs do? "
                    "(two variants' tunes, every trial on the held-out set at both lengths; TUNING_RANK.md)")
    sc_ = sub.add_parser("schema", help="print the JSON Schema of scenario files (registered components included)",
                         description="The JSON Schema (draft 2020-12) of a scenario file, from the same declarations "
                                     "the scenario check uses; docs/scenario.schema.json is this output.")
    sc_.add_argument("--out", default=None, help="write it to this file instead of stdout")
    sub.add_parser("components", help="list the registered observers, controllers and faults with their parameters",
                   description="Every component a scenario may name: its kind, its table and each parameter's "
                               "default, range and doc.")
    pc = sub.add_parser("precompile", help="compile the engine into the installed cache (make does, after installing)",
                        description="Compile the built-in components' loop for both kinds of arm (closed form, "
                                    "serial chains), so that a first run loads it instead of compiling (once).")
    pc.add_argument("--if-missing", action="store_true", help="nothing to do if these sources are compiled already")
    ex = sub.add_parser("export", help="a run folder of dftc run as one CSV, Parquet or MATLAB file", description=(
        "Read RUN_DIR (OUT/<scenario name>, written by dftc run: trace.npz, metrics.json) and write its samples as "
        "one file: columns t and <signal>[<joint>] (csv, parquet, whose schema metadata 'dftc' holds the run's "
        "metadata and metrics as JSON), or a MATLAB file with t, each signal as an N x n_joints array, metadata "
        "and metrics (mat)."))
    ex.add_argument("run_dir", metavar="RUN_DIR", help="a run's folder, written by dftc run")
    ex.add_argument("--format", required=True, choices=("csv", "parquet", "mat"), help="the file's format")
    ex.add_argument("--out", default=None, metavar="FILE", help="the file to write (default: RUN_DIR/trace.<format>)")
    v = sub.add_parser("validate", help="check a scenario file and exit", description=(
        "Parse and validate a scenario file; print its name and joint count, or the first problem."))
    v.add_argument("scenario")
    return p


def _replay_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="dftc campaign replay", description=(
        "Re-run one run of the campaign in DIR from its recorded axes and seed; write its trace, metrics.json "
        "and figures into DIR/replay/<run name>/; compare its rows with the dataset's (exit 1 if they differ)."))
    p.add_argument("dir", help="the campaign's folder (--out of dftc campaign)")
    p.add_argument("run", type=_whole, help="the run id (column run_id)")
    p.add_argument("--out", default=None, help="where to write the run (default: DIR/replay)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    return p


def _cluster_options(p, what: str) -> None:
    """--out, --scheduler, --workers and --restart of a command that runs chunks on Dask."""
    p.add_argument("--out", required=True, help=f"the {what}'s folder")
    p.add_argument("--scheduler", default=None, help="address of a running Dask scheduler (tcp://host:8786); "
                   "default: start a LocalCluster")
    p.add_argument("--workers", type=_positive, default=None,
                   help="worker processes of the LocalCluster (default: one per core)")
    p.add_argument("--restart", action="store_true", help=f"discard the results of a different {what} in DIR and "
                   "start over")


def _tune_replay_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="dftc tune replay", description=(
        "Re-run every run of one trial of the tune in DIR in this process and compare its rows with the stored "
        "ones (exit 1 if they differ); TRIAL is a trial number or 'base' (the file's own gains)."))
    p.add_argument("dir", help="the tune's folder (--out of dftc tune)")
    p.add_argument("trial", type=_trial, help="the trial number, or base")
    p.add_argument("--held-out", action="store_true", help="replay its runs on the held-out set")
    return p


def _trial(text: str):
    return "base" if text == "base" else _whole(text)


def _shipped_tunings() -> tuple:
    from dftc.studies.tune.spec import SHIPPED_TUNINGS
    return SHIPPED_TUNINGS


def _shipped_campaigns() -> tuple:
    from dftc.studies.campaign.spec import SHIPPED_CAMPAIGNS
    return SHIPPED_CAMPAIGNS


MAX_KEPT = 100_000


def _whole(text: str) -> int:
    if not text.isdigit() or len(text) > 18:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 0, got {text!r}")
    return int(text)


def _positive(text: str) -> int:
    if not text.isdigit() or len(text) > 4 or not 1 <= int(text) <= 4096:
        raise argparse.ArgumentTypeError(f"must be a whole number in [1, 4096], got {text!r}")
    return int(text)


def _run_ids(text: str) -> frozenset:
    """``0,5,10-20``: run ids and inclusive ranges, at most MAX_KEPT in all."""
    out: set = set()
    for part in text.split(","):
        lo, _, hi = part.strip().partition("-")
        if not lo.isdigit() or (hi and not hi.isdigit()) or len(lo) > 9 or len(hi) > 9:
            raise argparse.ArgumentTypeError(f"expected run ids and ranges such as 0,5,10-20, got {text!r}")
        a, b = int(lo), int(hi) if hi else int(lo)
        if b < a or len(out) + b - a + 1 > MAX_KEPT:
            raise argparse.ArgumentTypeError(f"expected increasing ranges, at most {MAX_KEPT} runs, got {text!r}")
        out.update(range(a, b + 1))
    return frozenset(out)


def _seeds(text: str) -> int:
    import argparse
    from dftc.studies.robustness import MAX_SEEDS
    try:
        value = int(text)
    except ValueError:
        value = 0
    if not 1 <= value <= MAX_SEEDS:
        raise argparse.ArgumentTypeError(f"must be a whole number in [1, {MAX_SEEDS}], got {text!r}")
    return value
