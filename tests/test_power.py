"""`study power`: counterbalanced, seeded draws from the pool; the power table; the CLI end to end."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import yaml
from helpers import small_protocol, study

from analysis.power import draw_studies, plan_power, pool_protocol_text, power_table
from study.errors import UsageError
from study.protocol import load_protocol, parse_protocol


@pytest.fixture(scope="module")
def protocol(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two tasks of 8 and 6, four conditions (a Williams square of 4 orders), one tiny episode each."""
    root = tmp_path_factory.mktemp("power")
    path = small_protocol(root, episodes=1, name="pw", tasks=[
        {"task": "cartpole", "participants": 8, "overrides": {"n_explore": 200, "fdm_epochs": 3}},
        {"task": "reacher", "participants": 6, "overrides": {"n_explore": 200, "fdm_epochs": 3, "max_steps": 30}}])
    return path


def pool_of(size: int, orders: int = 4) -> dict[str, list[tuple[int, int]]]:
    return {"cartpole": [(p, (p - 1) % orders) for p in range(1, size + 1)],
            "reacher": [(p, (p - 1) % orders) for p in range(101, 101 + size)]}


def test_the_pool_holds_twice_the_largest_study_in_whole_rounds_of_the_orders(protocol: Path) -> None:
    plan = plan_power(load_protocol(protocol), [4, 6], studies=10, alpha=0.05, fresh=False)
    assert plan.pool_size == 12 and plan.orders == {"cartpole": 4, "reacher": 4}
    pool = parse_protocol(pool_protocol_text(plan.protocol, plan.pool_size))
    assert [g.size for g in pool.tasks] == [12, 12] and pool.seed == plan.protocol.seed
    assert pool.name == "pw-power-pool" and len(pool.sets()) == 24


def test_studies_are_counterbalanced_seeded_draws_without_replacement(protocol: Path) -> None:
    plan = plan_power(load_protocol(protocol), [4, 6], studies=40, alpha=0.05, fresh=False)
    pool = pool_of(plan.pool_size)
    order = {p: k for sets in pool.values() for p, k in sets}
    studies = draw_studies(plan, pool, 6)
    assert studies == draw_studies(plan, pool, 6)
    for chosen in studies:
        for task, ids in chosen.items():
            assert len(set(ids)) == 6 and {p for p, _ in pool[task]} >= set(ids)
            assert sorted(order[p] for p in ids) == [0, 0, 1, 1, 2, 3]  # orders 0-3, then 0-1: as the design
    assert len({tuple(s["cartpole"]) for s in studies}) > 30  # different studies, not one repeated
    assert draw_studies(plan, pool, 4) != studies[:4]


def test_fresh_studies_share_no_set(protocol: Path) -> None:
    plan = plan_power(load_protocol(protocol), [2, 4], studies=5, alpha=0.05, fresh=True)
    assert plan.pool_size == 4 * 5 * (1 + 1)
    pool = pool_of(plan.pool_size)
    used = [p for n in (2, 4) for s in draw_studies(plan, pool, n) for p in s["cartpole"]]
    assert len(used) == 5 * (2 + 4) and len(set(used)) == len(used)


def test_bad_requests_are_refused_by_name(protocol: Path) -> None:
    p = load_protocol(protocol)
    with pytest.raises(UsageError, match="--n 1,4"):
        plan_power(p, [1, 4], 10, 0.05, False)
    with pytest.raises(UsageError, match="--alpha 1.5"):
        plan_power(p, [4], 10, 1.5, False)
    data = yaml.safe_load(protocol.read_text())
    data["tasks"].append(dict(data["tasks"][0]))
    with pytest.raises(UsageError, match="several groups of cartpole"):
        plan_power(parse_protocol(yaml.safe_dump(data)), [4], 10, 0.05, False)


def test_power_is_the_share_below_alpha_with_a_clopper_pearson_interval(protocol: Path) -> None:
    plan = plan_power(load_protocol(protocol), [4], studies=20, alpha=0.05, fresh=False)
    key = {"task": "cartpole", "analysis": "a", "measure": "m", "comparison": "c", "exploratory": False, "n": 4}
    p_adj = [0.01] * 5 + [0.05] + [0.2] * 13 + [None]  # 0.05 is not below alpha; not computed: not significant
    rows = pd.DataFrame([{**key, "test": "T", "study": i, "p": p, "p_adj": p} for i, p in enumerate(p_adj)]
                        + [{**key, "test": "U", "study": i, "p": 0.5, "p_adj": 0.5} for i in range(20)])
    table = power_table(rows, plan).set_index("test")
    assert table.loc["T", "power"] == 0.25 and table.loc["T", "computed"] == 19
    assert table.loc["T", "ci_low"] == pytest.approx(0.0866, abs=1e-4)  # Clopper-Pearson for 5 of 20
    assert table.loc["T", "ci_high"] == pytest.approx(0.4910, abs=1e-4)
    assert table.loc["U", "power"] == 0 and table.loc["U", "ci_high"] == pytest.approx(1 - 0.025 ** (1 / 20))
    assert table.loc["T", "design_n"] == 8


def test_study_power_writes_table_figures_and_resumes_from_its_cache(tmp_path: Path) -> None:
    protocol = small_protocol(tmp_path, episodes=1, name="pwcli", tasks=[
        {"task": "cartpole", "participants": 3, "overrides": {"n_explore": 200, "fdm_epochs": 3}}])
    data = yaml.safe_load(protocol.read_text())
    data["conditions"] = [c for c in data["conditions"] if c["id"] in ("teleop_action", "dcoach", "tips")]
    data["episodes"]["practice"] = 0
    protocol.write_text(yaml.safe_dump(data, sort_keys=False))
    out, pool = tmp_path / "report", tmp_path / "pool"
    args = ("power", "--protocol", str(protocol), "--data-dir", str(pool), "--out", str(out), "--n", "2,3",
            "--studies", "4", "--workers", "2")
    first = study(*args)
    csv = out / "tables" / "power.csv"
    assert first.stdout.strip().endswith(str(csv))
    table = pd.read_csv(csv)
    assert set(table["n"]) == {2, 3} and (table["studies"] == 4).all() and (table["pool_sets_per_task"] == 6).all()
    friedman = table[(table["analysis"] == "across conditions") & (table["measure"] == "performance")
                     & (table["test"] == "Friedman")]
    assert list(friedman["n"]) == [2, 3] and friedman["computed"].tolist() == [0, 4]  # N = 2 is below its minimum
    assert (out / "figures" / "power" / "performance--across-conditions--friedman.svg").exists()
    chunks = sorted((out / "cache" / "power").rglob("*.csv"))
    assert len(chunks) == 2
    chunks[1].unlink()  # as if killed while the N = 3 chunk ran
    again = study(*args)
    assert "4 studies read from" in again.stderr and "1/1 chunks" in again.stderr
    pd.testing.assert_frame_equal(pd.read_csv(csv), table)
    report = study("analyze", "--protocol", str(pool / "pool-protocol.yaml"), "--data-dir", str(pool), "--out",
                   str(out), "--skip-baselines")
    page = Path(report.stdout.strip().splitlines()[-1]).read_text(encoding="utf-8")
    assert 'id="power"' in page and "Clopper-Pearson" in page and "computed for another version" in page
