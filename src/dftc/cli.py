"""The command line: ``dftc run``, ``dftc reproduce``, ``dftc configurations``, ``dftc compare``,
``dftc evaluate``, ``dftc robustness``, ``dftc campaign`` (and ``dftc campaign replay``), ``dftc validate``,
``dftc schema``, ``dftc components``.

``dftc --plugin MODULE_OR_FILE ...`` (repeatable) imports the user's plugin before the command runs,
so that its components can be named in scenarios (docs/EXTENDING.md); so does DFTC_PLUGINS.

Bad input ends with one line on stderr that names the field and what is
allowed, and exit code 2, before anything is simulated (the output folders are
created and checked first). A run that diverges keeps what it computed, says
where it stopped, and exits with code 1.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __version__
from dftc.io.scenario import SHIPPED
from dftc.io.textio import one_line

EXIT_DIVERGED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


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
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    r = sub.add_parser("run", help="run one or more scenario files", description=(
        "Run scenario TOML files. Writes DIR/<scenario name>/metrics.json, trace.npz and figures. "
        "Several files run as one parallel batch; they must share the robot model, the networks and "
        "the time grid (dt, duration, control_period, record_every, max_samples)."))
    r.add_argument("scenario", nargs="+",
                   help="scenario file (.toml), or the name of a shipped one (" + ", ".join(SHIPPED) + ")")
    r.add_argument("--threads", type=int, default=None, help="cores for a batch (default: all)")
    r.add_argument("--out", default="out", help="output folder (default: out)")
    r.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    r.add_argument("--no-detection", action="store_true",
                   help="skip fault detection (by default each run with faults also runs its fault-free twin, "
                        "which sets the detection thresholds; metrics.json then holds 'detection')")
    rp = sub.add_parser("reproduce", help="run the paper's two configurations and write report.md", description=(
        "Run the shipped scenarios paper_config_a and paper_config_b, their fault-free twins and a "
        "step-halving check; write figures, metrics and DIR/report.md."))
    rp.add_argument("--out", default="out", help="output folder (default: out)")
    rp.add_argument("--docs", default=None, help="also write REPRODUCTION.md and figures/ into this folder")
    rp.add_argument("--no-step-check", action="store_true", help="skip the dt-halving check")
    c = sub.add_parser("configurations", help="the paper's parameters on every shipped arm (2-7 joints)",
                       description=("Run every shipped chain scenario with the paper's controller parameters "
                                    "unchanged and a fault on a middle joint; write DIR/CONFIGURATIONS.md."))
    c.add_argument("--out", default="out/configurations", help="output folder (default: out/configurations)")
    c.add_argument("--docs", default=None, help="also write CONFIGURATIONS.md and figures/ into this folder")
    cp = sub.add_parser("compare", help="every controller, gain regime and observer level on one scenario",
                        description=(
        "Run the scenario's 21 variants (dftc and dftc_nocomp in the paper and practical gain regimes, "
        "pid, computed_torque, smc; each at the observer levels local, torque_sensor, oracle), each with "
        "its fault-free twin; write DIR/comparison.csv, comparison.json and comparison.png."))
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
        "sweeps; write DIR/robustness.json."))
    rb.add_argument("--out", default="out/robustness", help="output folder (default: out/robustness)")
    rb.add_argument("--docs", default=None, help="also write ROBUSTNESS.md and figures/ into this folder")
    rb.add_argument("--threads", type=int, default=None, help="cores (default: all)")
    rb.add_argument("--seeds", type=_seeds, default=20, help="seeds per variant (default: 20)")
    cg = sub.add_parser("campaign", help="a fault campaign on Dask: FILE --out DIR (or: campaign replay DIR RUN)",
                        description=(
        "Run a campaign file (or a shipped campaign: " + ", ".join(_shipped_campaigns()) + "): every run of its "
        "grid or random samples, in chunks on a Dask LocalCluster (or --scheduler), written to DIR as a "
        "Parquet dataset (runs/, joints/, timing/) chunk by chunk, then DIR/summary.json, report.md and "
        "figures/. Rerunning the same command after an interruption runs only what is missing. "
        "`dftc campaign replay DIR RUN` re-runs one run and checks its row."))
    cg.add_argument("campaign", help="campaign file (.toml) or a shipped campaign's name")
    cg.add_argument("--out", required=True, help="the campaign's folder")
    cg.add_argument("--scheduler", default=None, help="address of a running Dask scheduler (tcp://host:8786); "
                    "default: start a LocalCluster")
    cg.add_argument("--workers", type=_positive, default=None,
                    help="worker processes of the LocalCluster (default: one per core)")
    cg.add_argument("--restart", action="store_true",
                    help="discard the results of a different campaign in DIR and start over")
    cg.add_argument("--keep-traces", type=_run_ids, default=frozenset(), metavar="IDS",
                    help="keep trace.npz and metrics.json of these run ids (e.g. 0,5,10-20) in DIR/traces/")
    cg.add_argument("--docs", default=None, help="also write CAMPAIGNS.md and figures/campaign/ into this folder")
    cg.add_argument("--quiet", action="store_true", help="no progress bar (it is drawn only on a terminal)")
    sc_ = sub.add_parser("schema", help="print the JSON Schema of scenario files (registered components included)",
                         description="The JSON Schema (draft 2020-12) of a scenario file, from the same declarations "
                                     "the scenario check uses; docs/scenario.schema.json is this output.")
    sc_.add_argument("--out", default=None, help="write it to this file instead of stdout")
    sub.add_parser("components", help="list the registered observers, controllers and faults with their parameters",
                   description="Every component a scenario may name: its kind, its table and each parameter's "
                               "default, range and doc.")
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


def _campaign(args) -> int:
    from dftc.studies.campaign.execute import CampaignFailed, run_campaign
    from dftc.studies.campaign.spec import resolve
    from dftc.io.outputs import prepare_output
    from dftc.io.schema import ScenarioError
    c = resolve(args.campaign)
    from dftc.studies.campaign.expand import count
    n = count(c)
    bad = sorted(r for r in args.keep_traces if r >= n)
    if bad:
        raise ScenarioError(f"--keep-traces: run {bad[0]} is not in the campaign (run ids 0..{n - 1})")
    prepare_output(args.out)
    if args.docs is not None:
        prepare_output(args.docs, option="--docs")
    log = None if args.quiet else (lambda m: print(m, file=sys.stderr))
    try:
        res = run_campaign(c, args.out, scheduler=args.scheduler, workers=args.workers, restart=args.restart,
                           keep=args.keep_traces, progress=None if not args.quiet else False, log=log,
                           docs=args.docs)
    except CampaignFailed as exc:
        print(f"dftc: {one_line(exc)}", file=sys.stderr)
        return EXIT_DIVERGED
    except KeyboardInterrupt:
        print(f"dftc: interrupted; every chunk written so far in {args.out} is complete: run the same command "
              "to finish", file=sys.stderr)
        return EXIT_INTERRUPTED
    rec = res["summary"]["overall"]["recovery"]
    print(f"{c.name}: {res['runs']} runs in {res['chunks']} chunks ({res['resumed']} found done, {res['ran']} run now) "
          f"in {res['wall_s']:.1f} s -> {args.out}")
    print(f"recovered: {rec['successes']} of {rec['n']}; summary: {Path(args.out) / 'summary.json'}, "
          f"report: {Path(args.out) / 'report.md'}")
    return 0


def _replay(argv) -> int:
    args = _replay_parser().parse_args(argv)
    from dftc.studies.campaign.replay import replay
    res = replay(args.dir, args.run, args.out, figures=not args.no_figures)
    name = f"run {res['run_id']} ({res['scenario']})"
    where = f" -> {res['folder']}" if res["folder"] else ": its scenario cannot be built (column error)"
    if not res["compared"]:
        print(f"{name}{where}; the dataset has no row for it yet")
    elif res["mismatches"]:
        print(f"dftc: {name}: the replay differs from the dataset in {', '.join(res['mismatches'])}", file=sys.stderr)
        return EXIT_DIVERGED
    else:
        print(f"{name} reproduced bit for bit{where}")
    return 0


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


def _load(ref: str):
    """A scenario file, or a shipped scenario by name."""
    from dftc.io.scenario import resolve
    return resolve(ref)


def _run(args) -> int:
    from dftc.engine.batch import BatchError, simulate_many
    from dftc.io.outputs import write_run
    from dftc.engine.sim import simulate
    scenarios = [_load(ref) for ref in args.scenario]
    names = [sc.name for sc in scenarios]
    for k, name in enumerate(names):
        if name in names[:k]:
            raise BatchError(f"scenario[{k}].name: {name!r} is used twice; each run needs its own output folder")
    from dftc.io.outputs import prepare_output
    from dftc.studies.reproduce import fault_free_runs
    calibrated = [sc for sc in scenarios if sc.faults and not args.no_detection]
    twins = [tw for sc in calibrated for tw in fault_free_runs(sc)]
    runs = scenarios + twins
    prepare_output(args.out, names)
    if len(scenarios) == 1:       # one file: its own timing, then its twin
        traces = [simulate(r) for r in runs]
    else:
        traces = simulate_many(runs, args.threads)
    twin_of, at = {}, len(scenarios)
    for sc in calibrated:
        k = sc.fdi["calibration_runs"]
        twin_of[sc.name], at = traces[at:at + k], at + k
    code = 0
    for sc, tr in zip(scenarios, traces):
        m = write_run(tr, args.out, figures=not args.no_figures, fault_free=twin_of.get(sc.name), fdi_settings=sc.fdi)
        print(f"{sc.name}: {m['simulated_time']:g} s simulated in {m['wall_time_s']:.2f} s -> "
              f"{Path(args.out) / sc.name}")
        if not tr.completed:
            print(f"dftc: {sc.name}: {tr.message}", file=sys.stderr)
            code = EXIT_DIVERGED
    if len(scenarios) > 1:
        print(f"batch of {len(traces)} runs ({len(twins)} fault-free twins for detection) in "
              f"{sum(t.wall_time_s for t in traces):.2f} s")
    elif twins:
        what = "its fault-free twin" if len(twins) == 1 else f"its {len(twins)} fault-free runs"
        print(f"{what} (detection thresholds) ran in {sum(t.wall_time_s for t in traces[1:]):.2f} s")
    return code


def _compare(args) -> int:
    from dftc.studies.compare import check, compare, diverged, summary
    from dftc.io.outputs import prepare_output
    sc = _load(args.scenario)
    check(sc, args.threads)
    prepare_output(args.out)
    rows = compare(sc, args.out, args.threads, log=print)
    print(summary(rows))
    print(f"rows: {Path(args.out) / 'comparison.csv'}; figure: {Path(args.out) / 'comparison.png'}")
    bad = diverged(rows)
    for controller, regime, observer in bad:
        print(f"dftc: {sc.name}: {controller} {regime} {observer} diverged (completed = false in comparison.csv)",
              file=sys.stderr)
    return EXIT_DIVERGED if bad else 0


def _outputs(args) -> None:
    """Create and check the output folders of the commands that write fixed ones, before they run."""
    from dftc.io.outputs import prepare_output
    from dftc.io.scenario import PAPER
    if args.command in ("reproduce", "configurations", "evaluate", "robustness"):
        from dftc.studies.configurations import CHAINS
        names = {"reproduce": PAPER, "configurations": CHAINS, "evaluate": (), "robustness": ()}[args.command]
        prepare_output(args.out, names)
        if args.docs is not None:
            prepare_output(args.docs, option="--docs")


def _plugins(argv: list[str]) -> list[str]:
    """Strip the leading ``--plugin X`` options (before the command) and load them."""
    from dftc.components import registry
    refs = []
    while argv[:1] == ["--plugin"] or (argv and argv[0].startswith("--plugin=")):
        if argv[0] == "--plugin":
            if len(argv) < 2:
                raise registry.DeclarationError("--plugin: expected a module name or a .py file")
            refs.append(argv[1])
            argv = argv[2:]
        else:
            refs.append(argv[0].split("=", 1)[1])
            argv = argv[1:]
    registry.load_environment()
    for ref in refs:
        registry.load_plugin(ref)
    return argv


def _components() -> str:
    from dftc.components import registry
    lines = []
    for c in registry.components():
        where = f"[{c.table}]" if c.kind != "fault" else "its [[faults]] entry"
        flag = " (centralized)" if c.centre else ""
        lines.append(f"{c.kind} {c.name}{flag}: {c.doc}; parameters in {where}"
                     + ("" if c.builtin else " (registered)"))
        for p in c.params:
            rng = "" if p.type in ("boolean", "expression") else (
                f" in {'(' if p.lo_open else '['}{'-inf' if p.lo is None else f'{p.lo:g}'}, "
                f"{'inf' if p.hi is None else f'{p.hi:g}'}{')' if p.hi_open else ']'}")
            default = "required" if p.required else f"default {p.default}"
            lines.append(f"    {p.name}: {p.doc} ({p.type}{rng}, {default})")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    from dftc.components.declare import DeclarationError
    try:
        argv = _plugins(argv)
    except DeclarationError as exc:
        print(f"dftc: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    replaying = argv[:2] == ["campaign", "replay"]
    args = None if replaying else _parser().parse_args(argv)
    from dftc.engine.batch import BatchError, check_threads
    from dftc.io.outputs import OutputError
    from dftc.io.scenario import ScenarioError
    try:
        if replaying:
            return _replay(argv[2:])
        if args.command == "campaign":
            return _campaign(args)
        check_threads(getattr(args, "threads", None))   # every command that takes --threads
        _outputs(args)
        if args.command == "schema":
            import json
            from dftc.io.json_schema import scenario_schema
            text = json.dumps(scenario_schema(), indent=1) + "\n"
            if args.out:
                from dftc.io.atomic import write_text
                write_text(Path(args.out), text)
            else:
                sys.stdout.write(text)
            return 0
        if args.command == "components":
            print(_components())
            return 0
        if args.command == "validate":
            sc = _load(args.scenario)
            print(f"{sc.name}: valid ({sc.n_joints} joints, {len(sc.faults)} faults)")
            return 0
        if args.command == "run":
            return _run(args)
        if args.command == "configurations":
            from dftc.studies.configurations import run_configurations
            rows = run_configurations(args.out, args.docs)
            print(f"report: {Path(args.out) / 'CONFIGURATIONS.md'}")
            return 0 if all(r["metrics"]["completed"] for r in rows) else EXIT_DIVERGED
        if args.command == "compare":
            return _compare(args)
        if args.command == "evaluate":
            from dftc.studies.compare import diverged
            from dftc.studies.evaluation import evaluate
            results = evaluate(args.out, args.docs, args.threads)
            print(f"report: {Path(args.out) / 'EVALUATION.md'}")
            return EXIT_DIVERGED if any(diverged(rows) for rows in results.values()) else 0
        if args.command == "robustness":
            from dftc.studies.robustness import robustness
            robustness(args.out, args.docs, args.threads, args.seeds, log=print)
            print(f"rows: {Path(args.out) / 'robustness.json'}")
            return 0
        if args.command == "reproduce":
            from dftc.studies.reproduce import reproduce
            res = reproduce(args.out, check_step=not args.no_step_check, docs_dir=args.docs)
            print(f"report: {Path(args.out) / 'report.md'}")
            return 0 if all(m["completed"] for m in res.metrics.values()) else EXIT_DIVERGED
    except (ScenarioError, BatchError, OutputError) as exc:
        print(f"dftc: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:          # a write that fails after the checks (a full disk, a folder removed)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"dftc: error: {one_line(where)}{one_line(exc.strerror or exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("dftc: interrupted; every file written so far is complete", file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0


if __name__ == "__main__":
    sys.exit(main())
