"""The Markdown tables of `rmr experiment NAME --markdown`, from the CSV a
run writes: values survive the CSV round trip and land in their columns."""

from rmr.formation import tables
from rmr.formation.experiments import fm_job, hull_job, write_csv


def _cells(table: str) -> list[list[str]]:
    return [[c.strip() for c in line.strip("|").split("|")] for line in table.splitlines()[2:]]


def test_fig44_rows_are_the_means_of_the_csv(tmp_path):
    rows = hull_job((10, 0)) + hull_job((10, 1))
    write_csv(rows, tmp_path / "fig4.4.csv")
    back = tables.read_rows(tmp_path / "fig4.4.csv")
    (a,) = _cells(tables.fig44(back, "a"))
    dt = [r for r in rows if (r["network"], r["algorithm"]) == ("DT", "CV")]
    assert a[0] == "10"
    assert a[3] == tables._sig(sum(r["deliveries"] for r in dt) / 2)
    (b,) = _cells(tables.fig44(back, "b"))
    assert b[6] == "10"                       # the relay's largest message: every robot


def test_fm_table_holds_only_the_listed_points(tmp_path):
    rows = fm_job((100, 4, 10, 40)) + fm_job((100, 8, 10, 40))
    write_csv(rows, tmp_path / "fm.csv")
    cells = _cells(tables.markdown("fm", tmp_path))
    assert [c[:3] for c in cells] == [["100", "4", "10"]]
    beta = next(r for r in rows if r["k"] == 4 and r["alpha"] == 0.05)["theorem_beta"]
    assert cells[0][5] == f"{beta:.2f}"


def test_read_rows_restores_types(tmp_path):
    write_csv([{"a": 1, "b": 0.5, "c": True, "d": "x"}], tmp_path / "t.csv")
    assert tables.read_rows(tmp_path / "t.csv") == [{"a": 1, "b": 0.5, "c": True, "d": "x"}]
