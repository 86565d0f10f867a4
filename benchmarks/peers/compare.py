"""Kelly's swing-up: cartpend_ocp against hand-written CasADi, each tool in fresh processes.

``python benchmarks/peers/compare.py [--quick] [--out DIR]`` runs :mod:`protocol` for every
tool, mesh and import mode in a fresh process, the tools interleaved round by round (so that a
load on the shared machine falls on all of them alike), and writes ``peers.json`` and
``peers.md`` (default: ``benchmarks/``). Before the first round one untimed process per
project variant with ``ocp.jit`` compiles its library into a cache folder of this run (the
package's "compile once, load after"), which every timed process then loads.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
PEERS = {
    "opti_mx": "Opti, MX",
    "opti_expanded": "Opti, expand + detect_simple_bounds",
    "sx_nlpsol": "SX + nlpsol",
    "sx_map": "SX interval mapped, MX nlpsol",
}
"""The hand-written CasADi tools (modules of this folder) and their names in the tables."""
PROJECT = {
    "default": "cartpend_ocp",
    "jit": "cartpend_ocp, ocp.jit",
    "fatrop-jit": "cartpend_ocp, ocp.jit + backend fatrop",
}
"""The package's variants (:data:`project.VARIANTS`) and their names in the tables."""
PLANS = {
    "full": {"meshes": [100, 400], "repeats": 3, "resolves": 5},
    "quick": {"meshes": [50], "repeats": 1, "resolves": 2},
}


def compare(meshes: list[int], repeats: int, resolves: int, variants=tuple(PROJECT)) -> dict:
    """Every tool's :mod:`protocol` figures, medians over ``repeats`` fresh processes."""
    tools = [(name, "default") for name in PEERS] + [("project", v) for v in variants]
    raw: dict[tuple, list[dict]] = {}
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "CARTPEND_OCP_CACHE": cache, "OPENBLAS_NUM_THREADS": "1"}
        for n in meshes:  # compile the JIT libraries once, untimed
            for variant in variants:
                if "jit" in variant:
                    _run(("project", variant), n, True, 1, env)
        for _ in range(repeats):
            for n in meshes:
                for tool in tools:
                    for preload in (False, True):
                        raw.setdefault((*tool, n, preload), []).append(
                            _run(tool, n, preload, resolves, env)
                        )
    rows = [_summary(runs) for runs in raw.values()]
    return {"meshes": meshes, "repeats": repeats, "resolves": resolves, "rows": rows}


def _run(tool: tuple[str, str], intervals: int, preload: bool, resolves: int, env) -> dict:
    name, variant = tool
    command = [sys.executable, str(HERE / "protocol.py"), name, str(intervals)]
    command += ["--resolves", str(resolves), "--variant", variant]
    command += ["--preload"] if preload else []
    done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=900)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def _summary(runs: list[dict]) -> dict:
    """The first run's identity and figures, every timing a median over the runs."""
    first = runs[0]
    out = {k: first[k] for k in ("tool", "variant", "intervals", "preload", "iterations",
                                  "objective", "success")}  # fmt: skip
    for key in ("imports", "first", "first_cpu", "build", "first_solve"):
        out[key] = _spread([r[key] for r in runs])
    for key in ("cold", "warm"):
        out[key] = _spread([r[key]["median"] for r in runs])
        out[key]["iterations"] = first[key]["iterations"]
        out[key]["objectives"] = first[key]["objectives"]
        out[key]["cpu"] = statistics.median(r[key]["cpu_median"] for r in runs)
        if first[key]["project"] and first[key]["project"][0]:
            out[key]["nlp"] = _spread([_nlp(r[key]["project"]) for r in runs])
    if first["project"]:
        out["first_nlp"] = _spread([r["project"]["build"] + r["project"]["solve"] for r in runs])
    return out


def _nlp(seconds: list[dict]) -> float:
    """Median build + Ipopt time [s] of a package's re-solves."""
    return statistics.median(s["build"] + s["solve"] for s in seconds)


def _spread(values: list[float]) -> dict:
    return {"median": statistics.median(values), "low": min(values), "high": max(values),
            "values": values}  # fmt: skip


# --- the report -----------------------------------------------------------------------------
def markdown(results: dict) -> str:
    """One table per mesh, and the package's lead over the best peer in each column."""
    parts = [
        "Kelly's swing-up, Radau degree 3, the same straight-line start for every tool; "
        f"medians of {results['repeats']} fresh processes per cell (min-max in brackets), "
        "tools interleaved. *first, imports in*: from before the tool's imports to its first "
        "solution (CasADi's and the package's imports, the Ipopt plugin's load, building, "
        "solving); *first, imports out*: the same with the imports and the plugin loaded "
        "before the timer; *re-solve*: the built solver again with the pole mass changed, "
        "from the straight line (*cold*) or from the previous solution's primal-dual point "
        "with Ipopt's warm-start options (*warm*). For the package every time is its whole "
        "call (with the guess and the independent verification, which no peer does); in "
        "brackets after it its NLP build + Ipopt time alone.\n",
    ]
    for n in results["meshes"]:
        parts.append(f"### N = {n}\n")
        parts.append(mesh_table(results, n))
    return "\n".join(parts)


def _cells(results: dict, n: int) -> dict:
    """``{(tool, variant): {"in": row, "out": row}}`` of the mesh ``n``."""
    cells: dict = {}
    for r in results["rows"]:
        if r["intervals"] == n:
            cells.setdefault((r["tool"], r["variant"]), {})["out" if r["preload"] else "in"] = r
    return cells


def mesh_table(results: dict, n: int) -> str:
    """The table of mesh ``n``, then the package's lead over the best peer per column."""
    cells = _cells(results, n)
    header = ["tool", "first, imports in ms", "first, imports out ms", "cold re-solve ms",
              "warm re-solve ms", "iter (first, cold, warm)"]  # fmt: skip
    lines = [_row(header), _row(["---"] * len(header))]
    for (tool, variant), pair in cells.items():
        name = PEERS.get(tool) or PROJECT[variant]
        out, inn = pair["out"], pair["in"]
        its = f"{out['iterations']}, {_its(out['cold'])}, {_its(out['warm'])}"
        lines.append(_row([name, _ms(inn["first"]), _ms(out["first"], out.get("first_nlp")),
                           _ms(out["cold"], out["cold"].get("nlp")),
                           _ms(out["warm"], out["warm"].get("nlp")), its]))  # fmt: skip
    lines.append("")
    for variant, ratios in leads(results, n).items():
        text = [f"{column} {whole:.2f}x" + (f" ({nlp:.2f}x in NLP time)" if nlp else "")
                for column, (whole, nlp) in ratios.items()]  # fmt: skip
        lines.append(f"- {PROJECT[variant]} against the best peer: " + "; ".join(text) + ".")
    return "\n".join(lines) + "\n"


COLUMNS = {
    "first, imports in": ("in", "first", None),
    "first, imports out": ("out", "first", "first_nlp"),
    "cold re-solve": ("out", "cold", "nlp"),
    "warm re-solve": ("out", "warm", "nlp"),
}
"""The compared columns: import mode, timing, and the package's NLP-only timing."""


def leads(results: dict, n: int) -> dict[str, dict[str, tuple[float, float | None]]]:
    """Per package variant and column: the best peer's time over the variant's whole call,
    and over its NLP build + Ipopt time alone (None where not measured)."""
    cells = _cells(results, n)
    out = {}
    for variant in PROJECT:
        ours = cells.get(("project", variant))
        if not ours:
            continue
        out[variant] = {}
        for column, (mode, key, nlp) in COLUMNS.items():
            best = min(
                _value(cells[(t, "default")][mode], key) for t in PEERS if (t, "default") in cells
            )
            inner = _value(ours[mode], key, nlp) if nlp else None
            out[variant][column] = (best / _value(ours[mode], key), best / inner if inner else None)
    return out


def _value(row: dict, key: str, nlp: str | None = None) -> float | None:
    if nlp is None:
        return row[key]["median"]
    target = row.get(nlp) if nlp == "first_nlp" else row[key].get(nlp)
    return target["median"] if target else None


def _ms(spread: dict, nlp: dict | None = None) -> str:
    m, lo, hi = (1000 * spread[k] for k in ("median", "low", "high"))
    text = f"{m:.3g} ({lo:.3g}-{hi:.3g})"
    return text + (f" [{1000 * nlp['median']:.3g}]" if nlp else "")


def _its(resolve: dict) -> str:
    its = resolve["iterations"]
    return str(its[0]) if len(set(its)) == 1 else f"{min(its)}-{max(its)}"


def _row(cells: list[Any]) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", type=Path, default=HERE.parent)
    parser.add_argument("--variants", default=",".join(PROJECT))
    args = parser.parse_args(argv)
    plan = PLANS["quick" if args.quick else "full"]
    results = compare(**plan, variants=tuple(args.variants.split(",")))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "peers.json").write_text(json.dumps(results, indent=1) + "\n")
    (args.out / "peers.md").write_text(markdown(results))
    print(markdown(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
