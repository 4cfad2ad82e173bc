"""The default job, in its small quick form: real teacher, real training, real runs."""

import pytest

from hpsl.jobs import apartment_job


def test_apartment_job_quick(tmp_path):
    pytest.importorskip("rerun")
    from hpsl.viz.rrd import read_recording

    lines = []
    result = apartment_job(sim="fake", demos_per_behavior=1, ticks=120, starts=("4",),
                           out=tmp_path, seed=0, echo=lines.append)
    text = "\n".join(lines)
    assert "trained in" in text and "recognition error" in text
    # measured (seed 0, one demonstration per behavior): error 0.098, Wake 99.7 %, Serve 99.9 %
    assert result["recognition_error"] < 0.2 < 0.375  # uniform guess over 4 behaviors: 0.375
    assert result["recognition"]["Wake"] > 0.9 and result["recognition"]["Serve"] > 0.9
    assert result["library_size"] > 100
    assert (tmp_path / "demonstrations.npz").is_file()
    run = result["runs"][0]
    assert run["start"] == "4" and run["visited"][0] == "4"
    rec = read_recording(run["recording"])
    ticks, trust = rec.scalars("prediction/trust")
    assert len(ticks) == 120
    assert {"tick", "sim_time"} <= rec.timelines


def test_apartment_job_rejects_unknown_start(tmp_path):
    with pytest.raises(Exception, match="nowhere"):
        apartment_job(sim="fake", demos_per_behavior=1, ticks=10, starts=("nowhere",), out=tmp_path)


def test_corridor_recognition_job_quick():
    from hpsl.jobs import corridor_recognition_job

    lines = []
    result = corridor_recognition_job(demos_per_skill=2, tests=1, seed=0, echo=lines.append)
    assert "Paper V" in lines[0]
    # a uniform guess over three skills scores 0.444; PSLH below PSLE as in Paper V
    # (measured with 10 + 10 runs: PSLE 0.317, PSLH 0.233)
    assert result["errors"]["PSLH"] < result["errors"]["PSLE"] < 0.444
    assert len(result["per_run"]["PSLE"]) == 1
