"""axes.csv's relative axes: the joined pairs by default, every pair or named ones on
request (``pairs=``), through the library, the output writer and the command line."""

from __future__ import annotations

import csv
import io

import pytest

import mechanisms
from workbench.app.cli import main
from workbench.app.outputs import write_axes_csv
from workbench.bridge import simulate
from workbench.errors import WorkbenchError
from workbench.model import GROUND
from workbench.motion.tables import axes_csv, axes_csv_pairs

DOOR_JOINED = [("U1", "U2"), ("U2", "L2"), ("L1", "L2")]  # J2, J3, J4; J1, J5: ground


def test_the_pairs_of_the_door():
    door = mechanisms.build("evolution_door")  # bodies U1, U2, L1, L2
    assert axes_csv_pairs(door) == axes_csv_pairs(door, "joined") == DOOR_JOINED
    every = axes_csv_pairs(door, "all")
    assert every == [("U1", "U2"), ("U1", "L1"), ("U1", "L2"), ("U2", "L1"), ("U2", "L2"),
                     ("L1", "L2")]
    # named pairs join the joined ones, in the order of "all"; others follow as named
    assert axes_csv_pairs(door, [("U2", "L1"), ("L2", "U1"), (GROUND, "U1"), ("U1", "U2"),
                                 ["L2", "U1"]]) == [
        ("U1", "U2"), ("U2", "L1"), ("U2", "L2"), ("L1", "L2"), ("L2", "U1"), (GROUND, "U1")]
    assert axes_csv_pairs(door, []) == DOOR_JOINED


def test_unjoined_bodies_have_no_default_pairs():
    free = mechanisms.build("free_body")
    assert axes_csv_pairs(free) == [] and axes_csv_pairs(free, "all") == []


@pytest.mark.parametrize("bad", ["some", 3, [("U1",)], [("U1", "U2", "L1")], ["U1U2"],
                                 [("U1", 2)]])
def test_bad_pairs_are_refused(bad):
    with pytest.raises(WorkbenchError, match="pairs"):
        axes_csv_pairs(mechanisms.build("evolution_door"), bad)


def test_a_name_that_is_no_body_is_refused():
    with pytest.raises(WorkbenchError, match="nobody"):
        axes_csv_pairs(mechanisms.build("evolution_door"), [("U1", "nobody")])


@pytest.fixture(scope="module")
def four_bar():
    return simulate(mechanisms.build("four_bar"), t_end=0.1, step=2e-3)


def _pairs_in(text: str) -> list[tuple[str, str]]:
    rows = csv.DictReader(io.StringIO(text))
    return list(dict.fromkeys((r["body_i"], r["body_j"]) for r in rows
                              if r["kind"] == "relative"))


def test_the_file_has_the_pairs_asked_for(four_bar, tmp_path):
    joined = [("crank", "coupler"), ("coupler", "rocker")]
    assert _pairs_in(axes_csv(four_bar)) == joined
    assert _pairs_in(axes_csv(four_bar, pairs="all")) == [
        ("crank", "coupler"), ("crank", "rocker"), ("coupler", "rocker")]
    assert _pairs_in(axes_csv(four_bar, pairs=[("rocker", "crank")])) == [
        *joined, ("rocker", "crank")]
    assert _pairs_in(axes_csv(four_bar, relative=False)) == []
    with pytest.raises(WorkbenchError, match="relative=False"):
        axes_csv(four_bar, relative=False, pairs="all")
    with pytest.raises(WorkbenchError, match="text=False needs a path"):
        axes_csv(four_bar, text=False)
    # the output writer passes them on, and writes the file without returning its text
    path = tmp_path / "axes.csv"
    columns = write_axes_csv(four_bar, path, pairs=[("crank", "rocker")])
    assert columns["second_order"] is True
    assert path.read_text(encoding="utf-8") == axes_csv(four_bar, pairs="all")
    write_axes_csv(four_bar, path)
    assert path.read_text(encoding="utf-8") == axes_csv(four_bar)


def test_the_command_line_writes_the_joined_pairs(tmp_path):
    assert main(["simulate", "four_bar", "--t-end", "0.1", "--step", "2e-3",
                 "--out", str(tmp_path)]) == 0
    text = (tmp_path / "axes.csv").read_text(encoding="utf-8")
    assert _pairs_in(text) == [("crank", "coupler"), ("coupler", "rocker")]


def test_the_pairs_in_the_order_of_all_whatever_is_named():
    """Joined and named pairs come in the order of ``"all"`` (a brute-force reference over
    every pair), the others after them in the order named."""
    import itertools
    import random

    chain = mechanisms.build("chain", links=12)
    names = chain.body_names
    every = axes_csv_pairs(chain, "all")
    assert every == list(itertools.combinations(names, 2))
    rng = random.Random(7)
    for _ in range(50):
        named = [tuple(rng.sample([*names, GROUND], 2)) for _ in range(rng.randint(0, 6))]
        got = axes_csv_pairs(chain, named)
        joined = {tuple(sorted((j.parent, j.child), key=names.index)) for j in chain.joints
                  if GROUND not in (j.parent, j.child)}
        wanted = [p for p in every if p in joined or p in named]
        tail = list(dict.fromkeys(p for p in named if p not in wanted))
        assert got == wanted + tail
