"""The README tells the truth: its Python example runs, its tables match the code, its commands exist."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from defic_arm.analysis import summarize
from defic_arm.cli import _parser
from defic_arm.controllers import CONTROLLERS
from defic_arm.paper import closed_form, run_rail
from defic_arm.scenario import SCHEMA

README = (Path(__file__).resolve().parent.parent / "README.md").read_text()


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def _table(header: str) -> dict[str, list[str]]:
    lines = README[README.index(header) :].splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("|"))
    rows = []
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows.append(cells)
    return {r[0]: r[1:] for r in rows}


def test_the_python_example_runs(tmp_path, monkeypatch, capsys):
    (code,) = _blocks("python")
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {})
    out = capsys.readouterr().out
    assert "settled at 12.0 N" in out
    assert float(out.split("path error ")[1].split(" mm")[0]) < 1.0  # mm RMS
    assert (tmp_path / "out/readme/polish.npz").is_file()


def test_the_two_commands_are_make_targets():
    (bash,) = [b for b in _blocks("bash") if "make demo" in b]
    makefile = (Path(__file__).resolve().parent.parent / "Makefile").read_text()
    for target in ("demo", "test"):
        assert f"make {target}" in bash
        assert re.search(rf"^{target}:", makefile, flags=re.M)


def test_the_laws_table_lists_every_registered_law():
    rows = _table("## The laws")
    assert {k.strip("`") for k in rows} == set(CONTROLLERS)


def test_the_command_line_section_lists_every_subcommand():
    sub = next(a for a in _parser()._actions if a.dest == "command")
    for name in sub.choices:
        assert f"defic-arm {name}" in README


def test_the_scenario_example_uses_only_known_keys():
    (toml,) = [b for b in _blocks("toml")]
    section = None
    for line in toml.splitlines():
        line = line.split("#")[0].strip()
        if line.startswith("["):
            section = line.strip("[]")
            assert section in SCHEMA
        elif "=" in line:
            key = line.split("=")[0].strip()
            assert key in (SCHEMA[section] if section else ("name", "description")), (section, key)


@pytest.fixture(scope="module")
def rail_runs():
    return {law: run_rail(law) for law in ("defic", "defic_ad", "fic")}


def test_the_reproduction_table_matches_the_simulation(rail_runs):
    rows = _table("## What the package reproduces")
    cf = closed_form()
    s = {law: summarize(t) for law, t in rail_runs.items()}
    d, ad, fic = s["defic"], s["defic_ad"], s["fic"]
    dv = rail_runs["defic"]
    accel = (dv.v[101:700, 0] - dv.v[100:699, 0]).mean() / dv.dt
    peak = {law: np.abs(t.tau).max() for law, t in rail_runs.items()}
    expected = {
        "DEFIC free-motion acceleration [m/s^2]": (cf.defic_acceleration, accel),
        "DEFIC impact time [s]": (cf.defic_impact_time, d.impact_time),
        "DEFIC impact speed [m/s]": (cf.defic_impact_speed, d.impact_speed),
        "DEFIC + active damping impact speed (terminal velocity) [m/s]": (cf.ad_terminal_velocity, ad.impact_speed),
        "DEFIC + active damping impact time [s]": (cf.ad_impact_time, ad.impact_time),
        "FIC impact time [s]": (cf.fic_impact_time, fic.impact_time),
        "FIC impact speed [m/s]": (cf.fic_impact_speed, fic.impact_speed),
        "final contact force, DEFIC and DEFIC + AD [N]": (5.0, d.final_force),
    }
    for label, (analytic, simulated) in expected.items():
        a, sim = rows[label]
        assert float(a) == pytest.approx(analytic, abs=2e-3), label
        assert float(sim) == pytest.approx(simulated, abs=2e-3), label
    a, sim = rows["peak actuator force, DEFIC / with active damping [N]"]
    shown = [float(x) for x in sim.split("/")]
    assert shown == pytest.approx([peak["defic"], peak["defic_ad"]], abs=0.1)


def test_the_shipped_scenarios_are_all_named():
    from defic_arm.scenario import shipped_scenarios

    listed = README[README.index("is a TOML file or the name of one in `robots/`") :].split("The live")[0]
    for name in shipped_scenarios():
        assert f"`{name}`" in listed, name


def test_the_outcome_table_matches_the_exit_statuses():
    from defic_arm.outcome import EXIT_STATUS

    rows = _table("## Outcomes and files")
    assert {k.strip("`"): int(v[1]) for k, v in rows.items()} == EXIT_STATUS
