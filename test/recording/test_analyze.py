"""``sea analyze`` on simulator recordings gives the numbers computed from the SimResult directly."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from sea_control.analysis.experiments import model_error_windows
from sea_control.analysis.metrics import table2_row
from sea_control.analysis.runs import load_run
from sea_control.cli import main as sea
from sea_control.core.scenario import load_scenarios
from sea_control.core.simulator import simulate
from sea_control.paths import scenario_dir
from sea_control.recording.simulated import write_sim_recording


def _short(file: str, duration: float, names: tuple[str, ...] | None = None):
    scs = load_scenarios(scenario_dir() / file)
    return {
        k: dataclasses.replace(v, duration=duration)
        for k, v in scs.items()
        if names is None or k.split("/")[-1] in names
    }


@pytest.fixture(scope="module")
def fig7(tmp_path_factory):
    sc = next(iter(_short("fig7_mrac_adaptation.yaml", 8.0).values()))
    r = simulate(sc)
    path = tmp_path_factory.mktemp("fig7") / "fig7.mcap"
    write_sim_recording(r, path)
    return r, path


def _analyze(capsys, *args: str) -> dict:
    assert sea(["analyze", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_model_following_and_tracking_match_the_simresult(fig7, capsys):
    r, path = fig7
    report = _analyze(capsys, str(path))
    run = report["runs"]["fig7"]
    assert run["model_following"]["windowed_error"] == pytest.approx(
        model_error_windows(r).tolist(), rel=1e-12
    )
    assert run["model_following"]["j_hat_over_true"] == pytest.approx(
        r["ctrl.j_hat"][-1] / r.scenario.plant.inertia, rel=1e-12
    )
    err = r["tau_l"] - r["tau_ld"]
    assert run["tracking"]["torque_rms_error"] == pytest.approx(float(np.sqrt(np.mean(err**2))), rel=1e-12)
    assert run["spring_stiffness"] == r.scenario.plant.stiffness
    timing = run["timing"]
    assert timing["joint_states"] == {
        "received": 8000,
        "expected": 8000,
        "lost": 0,
        "gaps": 0,
        "out_of_order": 0,
    }
    assert timing["rate_hz"] == pytest.approx(1000.0) and timing["commands_answered_fraction"] == 1.0
    assert run["messages"]["/sea/joint_states"] == 8000 and not run["events"]


def test_every_signal_survives_the_round_trip(fig7):
    r, path = fig7
    run = load_run(path)
    for key, values in r.signals.items():
        assert np.allclose(run[key], values, rtol=0, atol=1e-12 if key == "t" else 0.0), key


def test_decimated_internals_approximate_the_full_rate_metric(fig7, tmp_path):
    r, _ = fig7
    path = tmp_path / "decimated.mcap"
    write_sim_recording(r, path, internals_decimation=10)
    run = load_run(path)
    assert np.sum(np.isfinite(run["ctrl.theta_am"])) == 800
    from sea_control.analysis.runs import analyze_runs

    windows = analyze_runs([run])["runs"]["fig7"]["model_following"]["windowed_error"]
    assert windows == pytest.approx(model_error_windows(r).tolist(), rel=0.05)


def test_table2_columns_match_the_direct_computation(tmp_path, capsys):
    scs = _short("table2_ipc_settings.yaml", 6.0, ("baseline", "e_u_0.01"))
    results = {k: simulate(sc) for k, sc in scs.items()}
    paths = []
    for name, res in results.items():
        paths.append(tmp_path / f"{name.split('/')[-1]}.mcap")
        write_sim_recording(res, paths[-1])
    report = _analyze(capsys, *map(str, paths))
    mean_path = np.mean([res["theta_l"] for res in results.values()], axis=0)
    for name, res in results.items():
        imp = res.scenario.impedance
        direct = table2_row(
            res["theta_l"],
            res["tau_l"],
            res["imp.energy"],
            res["imp.f"],
            mean_path,
            imp.stiffness,
            res.scenario.plant.stiffness,
        )
        row = report["table2"]["rows"][name]
        assert row["ours"] == pytest.approx(direct.as_list(), rel=1e-12, abs=1e-15)
        assert row["paper"] == res.scenario.paper.get(name.split("/")[-1])
        assert report["runs"][name]["passivity"]["energy_min"] == pytest.approx(
            float(res["imp.energy"].min())
        )


def test_plots_and_text_report(fig7, tmp_path, capsys):
    _, path = fig7
    assert sea(["analyze", str(path), "--plots", str(tmp_path / "plots")]) == 0
    out = capsys.readouterr().out
    assert "model following, 2-s L2" in out and "joint_states received 8000 of 8000" in out
    pngs = sorted(p.name for p in (tmp_path / "plots").glob("*.png"))
    assert pngs == ["fig7_fig7.png", "windowed_error.png"]


def test_sim_out_writes_one_recording_per_variant(tmp_path, capsys):
    import yaml

    spec = yaml.safe_load((scenario_dir() / "fig8_dob_vs_mrac.yaml").read_text())
    spec["duration"] = 1.0
    spec["variants"] = dict(list(spec["variants"].items())[:2])
    scenario = tmp_path / "two.yaml"
    scenario.write_text(yaml.safe_dump(spec))
    assert sea(["sim", str(scenario), "--out", str(tmp_path / "run.mcap"), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    files = sorted(p.name for p in tmp_path.glob("run_*.mcap"))
    assert files == sorted(f"run_{v}.mcap" for v in spec["variants"])
    assert [row["recording"] for row in rows] == [str(tmp_path / f"run_{v}.mcap") for v in spec["variants"]]


def test_analyze_reports_missing_files_and_foreign_recordings(tmp_path, capsys):
    assert sea(["analyze", str(tmp_path / "nope.mcap")]) == 2
    assert "no recording at" in capsys.readouterr().err
    from sea_control.recording import RecordingWriter

    w = RecordingWriter(tmp_path / "other.mcap")
    w.add_topic("/other", "std_msgs/msg/Float64")
    w.close()
    assert sea(["analyze", str(tmp_path / "other.mcap")]) == 2
    assert "no /sea/joint_states messages" in capsys.readouterr().err


def _bag_directory(source, bag, with_metadata: bool):
    """What ``ros2 bag record -o bag`` leaves: ``bag/bag_0.mcap``, ``bag/bag_1.mcap`` (split),
    ``metadata.yaml``."""
    import yaml

    from sea_control.recording import Recording, RecordingWriter
    from sea_control.recording.rosbag2 import FileInfo, TopicInfo, bag_metadata, parse_qos_yaml

    bag.mkdir()
    rec = Recording.open(source)
    topics = rec.scan_channels()
    messages = list(rec.messages(decode=False))
    half = len(messages) // 2
    infos = []
    for i, part in enumerate((messages[:half], messages[half:])):
        w = RecordingWriter(bag / f"{bag.name}_{i}.mcap", metadata=rec.metadata)
        for topic, type_name in topics.items():
            w.add_topic(topic, type_name, parse_qos_yaml(rec.channel_metadata[topic]["offered_qos_profiles"]))
        for m in part:
            w.write(m.topic, m.data, m.log_time, m.publish_time)
        w.close()
        infos.append(FileInfo(f"{bag.name}_{i}.mcap", part[0].log_time, part[-1].log_time, len(part)))
    if with_metadata:
        counts = {t: sum(1 for m in messages if m.topic == t) for t in topics}
        meta = bag_metadata([TopicInfo(t, ty, message_count=counts[t]) for t, ty in topics.items()], infos)
        (bag / "metadata.yaml").write_text(
            yaml.safe_dump({"rosbag2_bagfile_information": meta}, sort_keys=False)
        )


@pytest.mark.parametrize("with_metadata", [True, False])
def test_analyze_reads_a_bag_directory_like_the_file(fig7, tmp_path, capsys, with_metadata):
    r, path = fig7
    _bag_directory(path, tmp_path / "run1", with_metadata)
    whole = _analyze(capsys, str(path))["runs"]["fig7"]
    bag = _analyze(capsys, str(tmp_path / "run1"))["runs"]["run1"]
    assert bag["files"] == [str(tmp_path / "run1" / f"run1_{i}.mcap") for i in range(2)]
    assert (
        bag["timing"]["joint_states"]
        == whole["timing"]["joint_states"]
        == {"received": 8000, "expected": 8000, "lost": 0, "gaps": 0, "out_of_order": 0}
    )
    assert bag["model_following"] == whole["model_following"] and bag["tracking"] == whole["tracking"]


def test_analyze_says_what_is_not_a_recording(tmp_path, capsys):
    notes = tmp_path / "notes.txt"
    notes.write_text("not a recording\n")
    assert sea(["analyze", str(notes)]) == 2
    err = capsys.readouterr().err
    assert f"{notes}: not an MCAP file" in err and "no /sea/joint_states" not in err
    empty = tmp_path / "empty_bag"
    empty.mkdir()
    assert sea(["analyze", str(empty)]) == 2
    assert "without metadata.yaml or *.mcap files" in capsys.readouterr().err
    sqlite = tmp_path / "sqlite_bag"
    sqlite.mkdir()
    (sqlite / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n"
        "  relative_file_paths: [sqlite_bag_0.db3]\n"
    )
    assert sea(["analyze", str(sqlite)]) == 2
    assert "storage 'sqlite3' is not supported" in capsys.readouterr().err
