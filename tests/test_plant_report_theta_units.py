"""The plant report's N-time figures label |s| with the unit of the loop's surface, as the
run's own surface figure does: a plant in ``m`` had ``|s|`` on the axis with no unit."""

from __future__ import annotations

from conftest import one_loop_file

from fvsafc.experiments.schema import parse_experiment
from fvsafc.experiments.subject import study_subject
from fvsafc.report import plant_report, reaching_section


def test_the_n_time_axis_carries_the_loop_unit(tmp_path, monkeypatch):
    text = one_loop_file(t_final=0.5).replace("[plant]\n", '[plant]\nunits = ["m"]\n', 1)
    subject = study_subject(parse_experiment(text, str(tmp_path / "u.toml")))
    seen = []
    real = reaching_section.theta_figure

    def keep(ctx, name, r, *args, **kw):
        path = real(ctx, name, r, *args, **kw)
        seen.append(path)
        return path

    import matplotlib.axes

    labels = []
    set_ylabel = matplotlib.axes.Axes.set_ylabel

    def record(self, label, *args, **kw):
        labels.append(label)
        return set_ylabel(self, label, *args, **kw)

    monkeypatch.setattr(reaching_section, "theta_figure", keep)
    monkeypatch.setattr(matplotlib.axes.Axes, "set_ylabel", record)
    config = plant_report.PlantReportConfig(subject, tmp_path / "rep", quick=True, seeds=1,
                                            progress=lambda m: None)
    ctx = plant_report._Ctx(config)
    ctx.fig_dir.mkdir(parents=True)
    plant_report._simulation(ctx)
    assert seen, "no N-time figure drawn"
    assert "|s| [m]" in labels and "|s|" not in labels, labels
