"""A tune's folder: the manifest, each generation's proposals, each trial as a campaign folder.

DIR/tune.json, tune.toml            the manifest (digest, the file as parsed) and a copy of the file
DIR/generations/gen-G.json          generation G's proposals (trial numbers and parameters), written
                                    before any of its runs
DIR/trials/trial-N/                 trial N's runs: a campaign folder (dftc campaign's Parquet parts,
                                    so ``dftc campaign replay`` works on it) and result.json, its
                                    objective, written once every part is
DIR/trials/base/, DIR/held_out/...  the file's own gains on the evaluation set; the held-out runs

Every file is written beside its place and renamed into it. A trial counts when its result.json is
there; a generation is told when all its trials count, so a killed tune loses at most the chunks
in flight and no trial is counted twice.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

from dftc import __version__
from dftc.io.atomic import write_text
from dftc.io.schema import ScenarioError
from dftc.io.textio import show

FORMAT = 1


def trial_label(number) -> str:
    return number if isinstance(number, str) else f"trial-{number:06d}"


class TuneStore:
    def __init__(self, out: str | Path):
        self.dir = Path(out)

    def manifest(self) -> dict | None:
        try:
            return json.loads((self.dir / "tune.json").read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as exc:
            raise ScenarioError(f"--out: {show(str(self.dir / 'tune.json'), 200)} is not a tune manifest ({exc})") \
                from None

    def open(self, tune, source_text: str | None, restart: bool = False) -> None:
        """Start or resume; a folder holding another tune is refused unless ``restart`` clears it."""
        old = self.manifest()
        digest = tune.digest()
        if old is None and (self.dir / "trials").exists() and not restart:
            raise ScenarioError(f"--out: {show(str(self.dir), 200)} holds trials without a manifest; use another "
                                "folder, or --restart to remove them")
        if old is not None and old.get("digest") != digest and not restart:
            raise ScenarioError(f"--out: {show(str(self.dir), 200)} holds tune {old.get('name')!r} "
                                f"({str(old.get('digest'))[:12]}), which differs from this file ({digest[:12]}); "
                                "use another folder, or --restart to discard it")
        if restart and (old is None or old.get("digest") != digest):
            self.clear()
            old = None
        self.dir.mkdir(parents=True, exist_ok=True)
        manifest = {"format": FORMAT, "name": tune.name, "digest": digest, "dftc": __version__,
                    "source": tune.source, "tune": tune.raw}
        if old is None and source_text is not None:
            write_text(self.dir / "tune.toml", source_text)
        if old != manifest:
            write_text(self.dir / "tune.json", json.dumps(manifest, indent=1) + "\n")

    def clear(self) -> None:
        for name in ("generations", "trials", "held_out", "figures", "best"):
            shutil.rmtree(self.dir / name, ignore_errors=True)
        for name in ("tune.json", "tune.toml", "results.json", "report.md", "best.toml", "study.journal"):
            (self.dir / name).unlink(missing_ok=True)

    def generation(self, g: int) -> list[dict] | None:
        p = self.dir / "generations" / f"gen-{g:06d}.json"
        try:
            return json.loads(p.read_text(encoding="utf-8"))["trials"]
        except FileNotFoundError:
            return None
        except (OSError, ValueError, KeyError) as exc:
            raise ScenarioError(f"--out: {show(str(p), 200)} is not a generation's proposals ({exc})") from None

    def write_generation(self, g: int, seed: int, trials: list[dict]) -> None:
        p = self.dir / "generations" / f"gen-{g:06d}.json"
        p.parent.mkdir(parents=True, exist_ok=True)
        write_text(p, json.dumps({"generation": g, "sampler_seed": seed, "trials": trials}, indent=1) + "\n")

    def trial_dir(self, label, held_out: bool = False) -> Path:
        return self.dir / ("held_out" if held_out else "trials") / trial_label(label)

    def result(self, label, held_out: bool = False) -> dict | None:
        p = self.trial_dir(label, held_out) / "result.json"
        try:
            return json.loads(p.read_text(encoding="utf-8"))
        except (FileNotFoundError, ValueError):
            return None

    def write_result(self, label, result: dict, held_out: bool = False) -> None:
        write_text(self.trial_dir(label, held_out) / "result.json", json.dumps(result, indent=1) + "\n")
