"""``dftc tune FILE --out DIR`` and ``dftc tune replay DIR TRIAL`` (docs/TUNING_FILES.md)."""
from __future__ import annotations

import sys
from pathlib import Path

from dftc.cli_parser import EXIT_DIVERGED, EXIT_INTERRUPTED, _tune_replay_parser
from dftc.io.textio import one_line


def tune_command(args) -> int:
    from dftc.studies.outputs import prepare_output
    from dftc.studies.tune import resolve
    from dftc.studies.tune.execute import TuneFailed, run_tune
    tune = resolve(args.tuning)
    prepare_output(args.out)
    log = None if args.quiet else (lambda m: print(m, file=sys.stderr))
    try:
        res = run_tune(tune, args.out, scheduler=args.scheduler, workers=args.workers, restart=args.restart,
                       progress=None if not args.quiet else False, log=log)
    except TuneFailed as exc:
        print(f"dftc: {one_line(exc)}", file=sys.stderr)
        return EXIT_DIVERGED
    except KeyboardInterrupt:
        print(f"dftc: interrupted; every trial and chunk written so far in {args.out} is complete: run the same "
              "command to finish", file=sys.stderr)
        return EXIT_INTERRUPTED
    best = res["best"]
    print(f"{tune.name}: {len(res['trials'])} trials ({res['resumed']} found done, {res['evaluated']} run now) "
          f"in {res['wall_s']:.1f} s -> {args.out}")
    if best is None:
        print("no trial is feasible (see report.md)")
        return EXIT_DIVERGED
    held = res["held_out"].get(str(best["number"]))
    who = "the file's own gains (no trial beat them)" if best["number"] == "base" else f"trial {best['number']}"
    print(f"best: {who}, objective {best['objective']:.4g} on the evaluation set"
          + (f", {held['objective']:.4g} on the held-out set" if held else "")
          + f"; scenario: {Path(args.out) / 'best.toml'}, report: {Path(args.out) / 'report.md'}")
    return 0


def tune_replay(argv) -> int:
    args = _tune_replay_parser().parse_args(argv)
    from dftc.studies.tune.trial_replay import replay
    res = replay(args.dir, args.trial, held_out=args.held_out)
    name = f"trial {res['trial']}" + (" (held-out set)" if args.held_out else "")
    if res["mismatches"]:
        print(f"dftc: {name}: the replay differs from the stored rows in {', '.join(res['mismatches'][:10])}",
              file=sys.stderr)
        return EXIT_DIVERGED
    print(f"{name}: {res['runs']} runs reproduced bit for bit; objective {res['objective']:.6g}")
    return 0


def tuning_command(args) -> int:
    from dftc.studies.outputs import prepare_output
    from dftc.studies.tuning_study import TRIALS, run_study, variant_name, variants
    known = {variant_name(*v) for v in variants()}
    for name in args.only or ():
        if name not in known:
            from dftc.io.schema import ScenarioError
            raise ScenarioError(f"--only: {name!r} is not a variant (arm__controller__observer, e.g. "
                                f"{sorted(known)[0]})")
    prepare_output(args.out)
    if args.docs is not None:
        prepare_output(args.docs, option="--docs")
    if args.rank:
        from dftc.studies.tuning_rank import rank_study
        rank_study(args.out, args.docs, args.workers, log=lambda m: print(m, file=sys.stderr))
        print(f"rows: {Path(args.out) / 'rank.json'}" + (f"; report: {Path(args.docs) / 'TUNING_RANK.md'}"
                                                          if args.docs else ""))
        return 0
    run_study(args.out, args.docs, args.trials or TRIALS, args.workers, set(args.only or ()) or None,
              log=lambda m: print(m, file=sys.stderr))
    print(f"rows: {Path(args.out) / 'tuning.json'}" + (f"; report: {Path(args.docs) / 'TUNING.md'}" if args.docs else ""))
    return 0
