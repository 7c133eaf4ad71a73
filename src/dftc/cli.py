"""The command line: ``dftc run``, ``dftc export``, ``dftc reproduce``, ``dftc configurations``, ``dftc compare``,
``dftc evaluate``, ``dftc robustness``, ``dftc campaign`` (and ``dftc campaign replay``), ``dftc tune`` (and
``dftc tune replay``), ``dftc validate``,
``dftc schema``, ``dftc components``.

``dftc --plugin MODULE_OR_FILE ...`` (repeatable) imports the user's plugin before the command runs,
so that its components can be named in scenarios (docs/EXTENDING.md); so does DFTC_PLUGINS. Each
plugin loaded says on stderr what it registered; one that registers nothing is refused.
``dftc --debug ...`` (or DFTC_DEBUG=1) runs the loop uncompiled, ``--verbose`` adds tracebacks.

Bad input ends with one line on stderr that names the field and what is
allowed, and exit code 2, before anything is simulated (the output folders are
created and checked first); so does a component declaration that is refused (its file and line
first). A run that diverges keeps what it computed, says where it stopped, and exits with code 1.
A user component whose step does not compile (or, under --debug, raises) ends with one line that
names its file and line, and exit code 3.
"""
from __future__ import annotations

import sys
from pathlib import Path

from dftc.cli_parser import EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_INTERRUPTED, _parser, _replay_parser  # noqa: F401
from dftc.cli_errors import component_failure, leading, load_plugins, rerun_uncompiled
from dftc.cli_tune import tune_command, tune_replay, tuning_command
from dftc.io.textio import one_line

def _campaign(args) -> int:
    from dftc.studies.campaign.execute import CampaignFailed, run_campaign
    from dftc.studies.campaign.spec import resolve
    from dftc.studies.outputs import prepare_output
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


def _load(ref: str):
    """A scenario file, or a shipped scenario by name."""
    from dftc.io.scenario import resolve
    return resolve(ref)


def _run(args) -> int:
    from dftc.cli_run import run_scenarios
    return run_scenarios([_load(ref) for ref in args.scenario], args.out, args.threads,
                         figures=not args.no_figures, detection=not args.no_detection, table=not args.quiet)


def _compare(args) -> int:
    from dftc.studies.compare import check, compare, diverged, summary
    from dftc.studies.outputs import prepare_output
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
    from dftc.studies.outputs import prepare_output
    from dftc.io.scenario import PAPER
    if args.command in ("reproduce", "configurations", "evaluate", "robustness"):
        from dftc.studies.configurations import CHAINS
        names = {"reproduce": PAPER, "configurations": CHAINS, "evaluate": (), "robustness": ()}[args.command]
        prepare_output(args.out, names)
        if args.docs is not None:
            prepare_output(args.docs, option="--docs")


def _components() -> str:
    from dftc.components import registry
    from dftc.io.levels import LEVEL_ALIASES
    lines = []
    for c in registry.components():
        where = f"[{c.table}]" if c.kind != "fault" else "its [[faults]] entry"
        flag = " (centralized)" if c.centre else ""
        named = [k for k, v in LEVEL_ALIASES.items() if v == c.name and c.kind == "observer"]
        flag += f" (former name {', '.join(named)}, accepted until the next release)" if named else ""
        lines.append(f"{c.kind} {c.name}{flag}: {c.doc}; parameters in {where}"
                     + ("" if c.builtin else " (registered)"))
        for p in c.params:
            rng = "" if p.type in ("boolean", "expression") else (
                f" in {'(' if p.lo_open else '['}{'-inf' if p.lo is None else f'{p.lo:g}'}, "
                f"{'inf' if p.hi is None else f'{p.hi:g}'}{')' if p.hi_open else ']'}"
                + (f", {p.bound}" if p.bound else ""))
            default = "required" if p.required else f"default {p.default}"
            lines.append(f"    {p.name}: {p.doc} ({p.type}{rng}, {default})")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    in_process = argv is not None
    given = sys.argv[1:] if argv is None else list(argv)
    from dftc.components.declare import DeclarationError
    try:
        opts, argv = leading(given)
    except DeclarationError as exc:
        print(f"dftc: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if opts.debug:
        code = rerun_uncompiled(given, in_process)
        if code is not None:
            return code
    try:
        load_plugins(opts.plugins)
        return _command(argv)
    except DeclarationError as exc:
        print(f"dftc: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:              # a user component's: one line; any other propagates
        code = component_failure(exc, opts)
        if code is None:
            raise
        return code


def _command(argv: list[str]) -> int:
    replaying = argv[:2] == ["campaign", "replay"]
    tune_replaying = argv[:2] == ["tune", "replay"]
    args = None if replaying or tune_replaying else _parser().parse_args(argv)
    from dftc.engine.batch import BatchError, check_threads
    from dftc.studies.outputs import OutputError
    from dftc.io.scenario import ScenarioError
    try:
        if replaying:
            return _replay(argv[2:])
        if tune_replaying:
            return tune_replay(argv[2:])
        if args.command == "campaign":
            return _campaign(args)
        if args.command == "tune":
            return tune_command(args)
        if args.command == "tuning":
            return tuning_command(args)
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
        if args.command == "precompile":
            from dftc.cli_precompile import PrecompileError, precompile
            try:
                precompile(args.if_missing)
            except PrecompileError as exc:
                print(f"dftc: error: {exc}", file=sys.stderr)
                return 1
            return 0
        if args.command == "validate":
            sc = _load(args.scenario)
            from dftc.engine.probe import check_registered
            check_registered()          # the plugins' steps compile, each alone (about a second each)
            print(f"{sc.name}: valid ({sc.n_joints} joints, {len(sc.faults)} faults)")
            return 0
        if args.command == "run":
            return _run(args)
        if args.command == "export":
            from dftc.studies.export import export
            print(f"{args.format}: {export(args.run_dir, args.format, args.out)}")
            return 0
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
            robustness(args.out, args.docs, args.threads, args.seeds, log=print, tuned=args.tuned)
            print(f"rows: {Path(args.out) / 'robustness.json'}")
            return 0
        if args.command == "reproduce":
            from dftc.studies.reproduce import RECORD_EVERY, reproduce
            every = RECORD_EVERY if args.record_every is None else args.record_every
            res = reproduce(args.out, check_step=not args.no_step_check, docs_dir=args.docs, record_every=every)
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
