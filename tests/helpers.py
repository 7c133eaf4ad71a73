"""Small shared test utilities."""
import json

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


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # JSON string escapes are valid TOML basic-string escapes
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(raw: dict) -> str:
    """A scenario dict as TOML text (every table inline; enough for this schema)."""
    return "".join(f"{json.dumps(k)} = {_toml_value(v)}\n" for k, v in raw.items())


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
