"""Campaigns: per-trial draws, determinism across workers/backends, reproduction, isolation.

Short trials of paper-ex4 (1 s instead of 30 s) with 150 N pushes, sensor noise and bias,
payload mismatch and plant friction ×0.5–2; every figure is compared exactly (bit for bit).
"""

from __future__ import annotations

import json
import signal
import tomllib

import numpy as np
import pytest

from vfix.campaign import (
    CampaignSpec,
    campaign_markdown,
    load_results,
    rerun_trial,
    run_campaign,
    trial_seed,
)
from vfix.campaign.toml_writer import dumps
from vfix.cli.main import main
from vfix.errors import ScenarioError
from vfix.scenarios import load_scenario

CAMPAIGN = """
[campaign]
seed = 7
trials = 3
duration = 1.0
[campaign.push]
magnitude = [100.0, 150.0]
direction = "sphere"
start = [0.1, 0.4]
duration = [0.2, 0.5]
[campaign.sensor]
noise_std_force = [0.0, 0.5]
bias_force = 1.0
bias_torque = 0.02
[campaign.payload]
mass = 1.0
mismatch = 0.1
[campaign.friction]
scale = [0.5, 2.0]
[campaign.start]
position = 0.003
"""

DIVERGING = """
[campaign]
seed = 3
duration = 0.6
[campaign.push]
magnitude = 30.0
start = 0.2
duration = 0.3
[campaign.sweep]
mode = "grid"
[campaign.sweep.parameters]
"operator[1].magnitude" = [30.0, 1e9, 60.0]
"""


@pytest.fixture(scope="module")
def campaign_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("campaign") / "c.toml"
    path.write_text(CAMPAIGN)
    return path


@pytest.fixture(scope="module")
def inline_run(tmp_path_factory, campaign_file):
    out = tmp_path_factory.mktemp("inline")
    summary = run_campaign("paper-ex4", out, campaign_file=campaign_file, workers=1)
    return out, summary


def _records(out):
    return {
        k: (r["seed"], r["status"], r["figures"], r["drawn"]) for k, r in load_results(out).items()
    }


def test_trial_draws_depend_only_on_campaign_seed_and_index():
    base = load_scenario("paper-ex4").data
    spec = CampaignSpec.from_table(tomllib.loads(CAMPAIGN)["campaign"])
    friction = ([1.0] * 6, [2.0] * 6)
    docs = [spec.trial_document(base, k, robot_friction=friction) for k in range(20)]
    # trial 13 alone is the same document as trial 13 after 0..12
    assert spec.trial_document(base, 13, robot_friction=friction) == docs[13]
    assert docs[0] != docs[1]
    for k, (doc, drawn) in enumerate(docs):
        assert doc["seed"] == trial_seed(7, k)
        assert tomllib.loads(dumps(doc)) == doc  # the written file is what runs
        push = doc["operator"][-1]
        assert push["type"] == "push" and 100.0 <= push["magnitude"] <= 150.0
        assert np.linalg.norm(push["direction"]) == pytest.approx(1.0, abs=1e-12)
        s = drawn["friction.scale"]
        assert 0.5 <= s <= 2.0
        np.testing.assert_allclose(doc["plant"]["viscous"], np.ones(6) * s, rtol=1e-15)
        np.testing.assert_allclose(doc["plant"]["coulomb"], np.full(6, 2.0) * s, rtol=1e-15)
        assert abs(doc["robot"]["model_payload_mass"] / doc["plant"]["payload_mass"] - 1) <= 0.1
        assert np.all(np.abs(doc["plant"]["sensor"]["bias"][:3]) <= 1.0)
        dp = np.subtract(doc["robot"]["start_position"], base["robot"]["start_position"])
        assert np.all(np.abs(dp) <= 0.003)
    # the base scenario document is not modified
    assert base == load_scenario("paper-ex4").data


def test_bad_campaign_keys_name_the_key():
    with pytest.raises(ScenarioError, match=r"campaign\.push\.magnitud.*did you mean 'magnitude'"):
        CampaignSpec.from_table({"push": {"magnitud": [0, 1]}})
    with pytest.raises(ScenarioError, match=r"campaign\.sensor\.noise_std_force.*lo <= hi"):
        CampaignSpec.from_table({"sensor": {"noise_std_force": [1.0, 0.0]}})


def test_worst_trial_file_reproduces_its_figures(inline_run, tmp_path):
    out, summary = inline_run
    assert summary["trials"] == 3 and summary["failures"] == 0
    rec = load_results(out)
    k = summary["worst_trial"]
    assert summary["worst"] == max(r["value"] for r in rec.values())
    assert summary["worst_rerun"]["reproduced"]
    assert (out / "histogram.png").is_file() and (out / "worst_timeseries.png").is_file()
    run_dir = tmp_path / "rerun"
    assert main(["run", str(out / "worst" / f"trial-{k:05d}.toml"), "--out", str(run_dir),
                 "--no-figures", "--quiet"]) == 0  # fmt: skip
    metrics = json.loads((run_dir / "metrics.json").read_text())
    for name in ("penetration_max", "min_signed_distance", "peak_operator_force", "peak_command"):
        assert metrics[name] == rec[k]["figures"][name], name
    # the CSV has one row per trial with the drawn push magnitude
    rows = (out / "trials.csv").read_text().splitlines()
    assert len(rows) == 4 and "drawn.push[0].magnitude" in rows[0]
    # `vfix report --campaign DIR` gets the worst case in mm
    assert f"| {summary['worst'] * 1e3:.4g} mm |" in campaign_markdown([out])


def test_two_workers_and_ray_give_identical_trials(inline_run, campaign_file, tmp_path):
    out1, _ = inline_run
    ref = _records(out1)
    assert len({r[2]["min_signed_distance"] for r in ref.values()}) == 3  # trials differ
    out2 = tmp_path / "pool"
    run_campaign("paper-ex4", out2, campaign_file=campaign_file, workers=2, figures=False)
    assert _records(out2) == ref
    out3 = tmp_path / "ray"
    handlers = [signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)]
    run_campaign(
        "paper-ex4", out3, campaign_file=campaign_file, workers=2, backend="ray", figures=False
    )
    assert _records(out3) == ref
    # ray.init's SIGINT/SIGTERM handlers do not outlive the campaign
    assert [signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)] == handlers


def test_a_diverging_trial_is_recorded_and_the_campaign_resumes(tmp_path):
    cfile = tmp_path / "div.toml"
    cfile.write_text(DIVERGING)
    out = tmp_path / "div"
    args = ["campaign", "paper-ex4", "--campaign", str(cfile), "--out", str(out),
            "--no-figures", "--quiet"]  # fmt: skip
    assert main(args) == 0  # a failed trial alone does not fail the command
    rec = load_results(out)
    assert [rec[k]["status"] for k in range(3)] == ["ok", "failed", "ok"]
    assert "SimulationError" in rec[1]["reason"]
    assert (out / "failed" / "trial-00001.toml").is_file()
    lines = (out / "trials.jsonl").read_text().count("\n")
    # rerun: resumes (nothing left to run), and --fail-on-violation turns the failure into exit 1
    assert main([*args, "--fail-on-violation"]) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["run"]["trials_run"] == 0 and summary["failures"] == 1
    assert (out / "trials.jsonl").read_text().count("\n") == lines
    # extending the campaign runs only the new trial (point 0 again, a new seed)
    assert main([*args, "--trials", "4"]) == 0
    rec4 = load_results(out)
    assert len(rec4) == 4 and rec4[3]["point"] == 0 and rec4[3]["seed"] != rec4[0]["seed"]
    assert all(rec4[k] == rec[k] for k in range(3))
    sweep = json.loads((out / "summary.json").read_text())["sweep"]
    points = [(p["parameters"]["operator[1].magnitude"], p["trials"], p["failures"]) for p in sweep]
    assert points == [(30.0, 2, 0), (1e9, 1, 1), (60.0, 1, 0)]
    # any trial reruns alone (here trial 2, after 0, 1 ran elsewhere) with identical figures
    alone = rerun_trial("paper-ex4", out, 2, campaign_file=cfile)
    assert alone["reproduced"] and alone["figures"] == rec[2]["figures"]
    assert (out / "trial-00002" / "metrics.json").is_file()
    # another campaign in the same directory is refused
    with pytest.raises(ScenarioError, match="holds another campaign"):
        run_campaign("paper-ex4", out, campaign_file=cfile, seed=99, figures=False)
