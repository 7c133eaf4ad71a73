"""Small shared test utilities."""
from dataclasses import dataclass

from dftc import cli


def rk4(f, x0, dt, steps):
    """Classic fixed-step RK4 for x' = f(x), an integrator independent of the engine's."""
    x = x0.copy()
    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


@dataclass(frozen=True)
class RawToml:
    """A TOML value written verbatim: integers beyond Python's int-to-str limit, 10 000-deep arrays."""
    text: str


def _toml_str(s: str) -> str:
    out = ['"']
    for c in s:
        if c in '"\\':
            out.append("\\" + c)
        elif ord(c) < 0x20 or ord(c) == 0x7F:
            out.append(f"\\u{ord(c):04x}")
        else:
            out.append(c)
    return "".join(out) + '"'


def _toml_value(v) -> str:
    if isinstance(v, RawToml):
        return v.text
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)            # nan, inf and -inf are TOML too
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_str(str(k))} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(raw: dict) -> str:
    """A scenario dict as TOML text, every sub-table inline (RawToml values verbatim)."""
    return "".join(f"{_toml_str(str(k))} = {_toml_value(v)}\n" for k, v in raw.items())


def run_main(argv, capsys):
    """main(argv) -> (exit code, stdout, stderr); argparse's SystemExit is turned into its code."""
    try:
        code = cli.main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def shortened(sc, duration, onset=None):
    """``sc`` cut to ``duration`` s, its faults acting from ``onset`` instead (or removed if None):
    a scenario refuses a fault that would start after its end."""
    faults = [] if onset is None else [{**f, "onset": onset} for f in sc.to_dict()["faults"]]
    return sc.replace({"simulation.duration": duration, "faults": faults})


def setter(path, value):
    """A change of a raw scenario dict: raw[path...] = value (path: a tuple of keys and indices)."""
    def change(raw):
        node = raw
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
    return change
