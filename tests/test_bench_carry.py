"""benchmarks/run.py --carry-over: a case or ratio kept from an earlier file keeps the date of the
run that measured it, however many files it was carried through."""

import importlib.util
from pathlib import Path

spec = importlib.util.spec_from_file_location("bench_run", Path(__file__).parents[1] / "benchmarks" / "run.py")
bench = importlib.util.module_from_spec(spec)
spec.loader.exec_module(bench)


def measured(date, cases, ratios, carried=None):
    report = {"machine": {"date": date}, "repeat": 1, "cases": {c: {"1": {}} for c in cases},
              "ratios": {k: 1.0 for k in ratios}}
    if carried is not None:
        report["carried_over"] = carried
    return report


def dated(carried):
    """(case or ratio) -> date, from a carried_over record and its earlier ones."""
    out = {}
    while carried:
        for name in carried["cases"] + carried["ratios"]:
            out[name] = carried["date"]
        carried = carried.get("earlier", {})
    return out


def test_twice_carried_entries_keep_their_first_date():
    first = measured("day1", ["a", "b", "c"], ["ra", "rb"])
    second = measured("day2", ["a"], ["ra"])
    bench.carry_over(second, first)           # b, c, rb from day 1
    third = measured("day3", ["a", "b"], ["ra"])
    bench.carry_over(third, second)           # c, rb still from day 1; nothing from day 2 but...
    dates = dated(third["carried_over"])
    assert dates == {"c": "day1", "rb": "day1"}
    assert set(third["cases"]) == {"a", "b", "c"} and set(third["ratios"]) == {"ra", "rb"}
    fourth = measured("day4", ["b"], [])
    bench.carry_over(fourth, third)           # a, ra from day 3; c, rb from day 1
    assert dated(fourth["carried_over"]) == {"a": "day3", "ra": "day3", "c": "day1", "rb": "day1"}
