"""Figures on a fixed layout stay readable; the figure worker changes no byte and no outcome."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from exo_pin.dynamics.spring import SpringLaw
from exo_pin.figures import Margins, grid_figure, save_png
from exo_pin.gait.gait_input import load_gait_input
from exo_pin.gait.plot import fit_figure, plot_fit
from exo_pin.mechanism.kinematics import closed_form
from exo_pin.output_folder import OutputFolder
from exo_pin.report import figure_server, figure_worker, plots
from exo_pin.report.figure_worker import FigureJob, FigureWorker
from exo_pin.study.torques import run_torque_study
from tests import figure_jobs

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def study(leg):
    gait = load_gait_input(None)
    spring = SpringLaw.from_user(2.0, 0.0, leg.spring_reference_length_m)
    result = run_torque_study(gait, spring, mech=leg).result
    return gait, result, closed_form(result.trajectory.q_act, leg.params, check=False)


def _run_figures(study):
    gait, r, pose = study
    return {
        "torques": plots.torques_figure(r),
        "spring": plots.spring_figure(r),
        "angles": plots.angle_relations_figure(pose, "α, β, β1 along the gait cycle"),
        "angles, untitled": plots.angle_relations_figure(pose),
    }


def _boxes(fig):
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    axes = [ax.get_tightbbox(renderer) for ax in fig.axes]
    titles = [t.get_window_extent(renderer) for t in fig.texts if t.get_text()]
    return fig.bbox, axes, titles


def _overlap_px(a, b) -> float:
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    return min(w, h) if w > 0 and h > 0 else 0.0


def _assert_readable(fig, name: str) -> None:
    canvas, axes, titles = _boxes(fig)
    for i, box in enumerate([*axes, *titles]):
        assert box.x0 >= canvas.x0 - 1 and box.x1 <= canvas.x1 + 1, (name, i, box, canvas)
        assert box.y0 >= canvas.y0 - 1 and box.y1 <= canvas.y1 + 1, (name, i, box, canvas)
    boxes = [*axes, *titles]
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert _overlap_px(boxes[i], boxes[j]) <= 1.0, (name, i, j, boxes[i], boxes[j])


def test_fixed_layout_figures_keep_every_label_on_the_canvas_and_apart(study) -> None:
    """Every axes' labels, ticks and titles inside the canvas; no two panels' texts (or the
    figure's title) overlap: what constrained layout would have ensured, checked instead."""
    for name, fig in _run_figures(study).items():
        _assert_readable(fig, name)


def test_the_gait_fit_figure_is_readable(study) -> None:
    gait, _, _ = study
    _assert_readable(fit_figure(gait.trial, gait.cycle, gait.fit), "gait fit")


def test_the_torque_curves_draw_the_result_and_travel_without_the_dynamics(study, tmp_path):
    """The worker's copy of a torque study (plain arrays) draws the same two figures, and a
    fresh process unpickles it without importing Pinocchio."""
    _, r, _ = study
    curves = plots.TorqueCurves.of(r)
    assert plots.TorqueCurves.of(curves) is curves
    for draw in (plots.plot_torques, plots.plot_spring):
        a, b = tmp_path / f"{draw.__name__}_r.png", tmp_path / f"{draw.__name__}_c.png"
        draw(r, a)
        draw(curves, b)
        assert a.read_bytes() == b.read_bytes()
    code = (
        "import pickle, sys; c = pickle.load(sys.stdin.buffer); "
        "print(c.k_N_per_mm, 'pinocchio' in sys.modules)"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], input=pickle.dumps(curves), capture_output=True, timeout=120
    )
    assert proc.stdout.decode().split() == [f"{r.spring.k_N_per_mm}", "False"], proc.stderr


def test_a_deliberately_crowded_layout_is_caught(study) -> None:
    """The readability check can fail: no room between the columns puts labels on panels."""
    _, _, pose = study
    fig = plots.angle_relations_figure(pose)
    fig.subplots_adjust(wspace=0.0, left=0.0)
    with pytest.raises(AssertionError):
        _assert_readable(fig, "crowded")


@pytest.mark.parametrize("transparent", [False, True])
def test_the_png_written_here_has_the_pixels_savefig_writes(tmp_path, transparent) -> None:
    """save_png's own encoder is lossless: Pillow reads back matplotlib's pixels, at the dpi
    asked; RGB when the canvas is opaque, RGBA when it is not."""
    from PIL import Image

    def figure():
        fig, (ax,) = grid_figure((3.0, 2.5), 1, 1)
        ax.fill_between([0.0, 1.0, 2.0], [0.0, 2.0, 1.0], color="C1", alpha=0.4)
        ax.plot([0.0, 2.0], [1.0, 0.5], "o-", label="θ [N·m]")
        ax.legend()
        if transparent:
            fig.patch.set_alpha(0.0)
        return fig

    save_png(figure(), tmp_path / "here.png", dpi=90)
    figure().savefig(tmp_path / "savefig.png", dpi=90)
    with Image.open(tmp_path / "here.png") as here, Image.open(tmp_path / "savefig.png") as ref:
        assert here.mode == ("RGBA" if transparent else "RGB") and here.size == ref.size
        # pHYs counts whole pixels per metre: 90 dpi is 3543 of them, as savefig writes
        assert here.info["dpi"] == ref.info["dpi"] == pytest.approx((90.0, 90.0), abs=0.0127)
        assert (np.asarray(here.convert("RGBA")) == np.asarray(ref.convert("RGBA"))).all()
    save_png(figure(), tmp_path / "other.pdf", dpi=90)  # other formats: savefig's
    assert (tmp_path / "other.pdf").read_bytes().startswith(b"%PDF")


def test_grid_figure_places_axes_at_the_margins_asked() -> None:
    m = Margins(left=1.0, right=0.5, bottom=0.75, top=0.25, hspace=0.5, wspace=0.4)
    fig, axes = grid_figure((10.0, 6.0), 2, 3, margins=m)
    assert len(axes) == 6
    w, h = 10.0, 6.0
    aw, ah = (w - 1.0 - 0.5 - 2 * 0.4) / 3, (h - 0.75 - 0.25 - 0.5) / 2
    for k, ax in enumerate(axes):
        row, col = divmod(k, 3)
        box = ax.get_position()
        assert box.x0 * w == pytest.approx(1.0 + col * (aw + 0.4))
        assert box.width * w == pytest.approx(aw)
        assert box.y1 * h == pytest.approx(h - 0.25 - row * (ah + 0.5))
        assert box.height * h == pytest.approx(ah)
    with pytest.raises(ValueError, match="no room"):
        grid_figure((2.0, 2.0), 4, 1)


# --- the figure worker -----------------------------------------------------------------------


def _jobs(n: int = 4) -> list[FigureJob]:
    return [FigureJob(f"sq{i}.png", figure_jobs.square, (2.0 + 0.5 * i,)) for i in range(n)]


REPORTS: dict[str, dict[str, str] | None] = {}
"""What the last worker of each output folder reported (name → "ok" or its error)."""


def _write(tmp: Path, jobs, *, enabled: bool, remote: int) -> dict[str, bytes]:
    with OutputFolder(tmp, "test") as folder, FigureWorker(enabled) as worker:
        started = worker.running
        paths = worker.write(folder, jobs, remote=remote)
        REPORTS[tmp.name] = worker._results
    assert started == enabled
    assert [p.name for p in paths] == [j.name for j in jobs]
    return {p.name: p.read_bytes() for p in paths}


@pytest.fixture()
def in_repo(monkeypatch):
    """The worker imports the tests' drawing functions: run it from the repository."""
    monkeypatch.chdir(ROOT)


def test_the_worker_writes_the_same_bytes_as_this_process(tmp_path, in_repo) -> None:
    here = _write(tmp_path / "here", _jobs(), enabled=False, remote=2)
    there = _write(tmp_path / "there", _jobs(), enabled=True, remote=2)
    assert here == there and len(here) == 4
    assert REPORTS["there"] == {"sq2.png": "ok", "sq3.png": "ok"}  # drawn by the worker


def test_the_run_figures_drawn_by_the_worker_equal_those_drawn_here(study, tmp_path) -> None:
    gait, _, pose = study
    jobs = [
        FigureJob("angles.png", plots.plot_angle_relations, (pose,), {"title": "t"}),
        FigureJob("fit.png", plot_fit, (gait.trial, gait.cycle, gait.fit)),
    ]
    assert _write(tmp_path / "a", jobs, enabled=False, remote=2) == _write(
        tmp_path / "b", jobs, enabled=True, remote=2
    )
    assert REPORTS["b"] == {"angles.png": "ok", "fit.png": "ok"}


@pytest.mark.parametrize("draw", [figure_jobs.only_in, figure_jobs.dies_elsewhere])
def test_what_the_worker_fails_to_draw_is_drawn_here(draw, tmp_path, in_repo) -> None:
    jobs = [FigureJob(f"f{i}.png", draw, (os.getpid(), 2.0 + i)) for i in range(3)]
    assert _write(tmp_path / "w", jobs, enabled=True, remote=2) == _write(
        tmp_path / "h", jobs, enabled=False, remote=2
    )
    failed = "RuntimeError: not drawn in this process"
    expected = {} if draw is figure_jobs.dies_elsewhere else {"f1.png": failed, "f2.png": failed}
    assert REPORTS["w"] == expected


def test_a_hung_worker_is_given_up_and_its_figures_drawn_here(
    tmp_path, in_repo, monkeypatch
) -> None:
    monkeypatch.setattr(figure_worker, "TIMEOUT_S", 1.0)
    jobs = [
        FigureJob(f"f{i}.png", figure_jobs.hangs_elsewhere, (os.getpid(), 2.0 + i))
        for i in range(2)
    ]
    with OutputFolder(tmp_path / "w", "test") as folder, FigureWorker(True) as worker:
        proc = worker._proc
        paths = worker.write(folder, jobs, remote=1)
        assert worker._results == {} and proc is not None and proc.poll() is None
    assert proc.returncode is not None  # killed on the way out
    expected = _write(tmp_path / "h", jobs, enabled=False, remote=1)
    assert {p.name: p.read_bytes() for p in paths} == expected


def test_the_worker_draws_on_several_processes_the_bytes_of_one(tmp_path, in_repo) -> None:
    """Two jobs that each wait for the other's process: done only if two lanes draw at once."""
    lanes = figure_server.lanes_for(2)
    if lanes < 2:
        pytest.skip("one core: the worker draws on one process")
    marks = tmp_path / "marks"
    marks.mkdir()
    jobs = [FigureJob(f"m{i}.png", figure_jobs.meet, (str(marks), 2, 2.0 + i)) for i in range(2)]
    there = _write(tmp_path / "there", jobs, enabled=True, remote=2)
    assert REPORTS["there"] == {"m0.png": "ok", "m1.png": "ok"}
    assert len(list(marks.iterdir())) == 2  # two processes, each drew one
    squares = [FigureJob(f"m{i}.png", figure_jobs.square, (2.0 + i,)) for i in range(2)]
    assert there == _write(tmp_path / "here", squares, enabled=False, remote=0)


def test_the_worker_is_handed_the_costliest_figures_first(tmp_path, in_repo) -> None:
    costs = (1.0, 3.0, 2.0, 3.0)
    jobs = [
        FigureJob(f"sq{i}.png", figure_jobs.square, (2.0,), cost=c) for i, c in enumerate(costs)
    ]
    with OutputFolder(tmp_path, "test") as folder, FigureWorker(True) as worker:
        worker.write(folder, jobs, remote=4)
        assert worker._dir is not None
        with (worker._dir / figure_worker.JOBS_FILE).open("rb") as fh:
            order = [name for name, *_ in pickle.load(fh)]
    assert order == ["sq1.png", "sq3.png", "sq2.png", "sq0.png"]  # by cost, ties in order


def test_hung_lanes_are_ended_with_the_worker(tmp_path, in_repo, monkeypatch) -> None:
    """Every process the worker forked goes with it: none is left once the run is over."""
    monkeypatch.setattr(figure_worker, "TIMEOUT_S", 1.0)
    jobs = [
        FigureJob(f"f{i}.png", figure_jobs.hangs_elsewhere, (os.getpid(), 2.0 + i))
        for i in range(2)
    ]
    with OutputFolder(tmp_path / "w", "test") as folder, FigureWorker(True) as worker:
        proc = worker._proc
        assert proc is not None
        worker.write(folder, jobs, remote=2)
    assert proc.returncode is not None
    deadline = time.monotonic() + 30.0  # killed lanes are reaped by init, soon
    while _group_alive(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _group_alive(proc.pid)  # no process is left in the worker's group


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def test_an_error_in_a_figure_reaches_the_run_as_without_worker(tmp_path, in_repo) -> None:
    jobs = [*_jobs(1), FigureJob("bad.png", figure_jobs.always_fails)]
    for enabled in (False, True):
        with pytest.raises(ValueError, match="cannot be drawn"):
            _write(tmp_path / str(enabled), jobs, enabled=enabled, remote=1)
        assert not list((tmp_path / str(enabled)).glob("*bad*"))
        assert (tmp_path / str(enabled) / "sq0.png").is_file()


def test_a_worker_that_cannot_start_or_a_job_it_cannot_take_costs_nothing(
    tmp_path, in_repo, monkeypatch
) -> None:
    expected = _write(tmp_path / "ref", _jobs(2), enabled=False, remote=0)
    local = [FigureJob("sq0.png", lambda side, path: figure_jobs.square(side, path), (2.0,))]
    assert _write(tmp_path / "lambda", local + _jobs(2)[1:], enabled=True, remote=2) == expected
    monkeypatch.setattr(sys, "executable", str(tmp_path / "no-python"))
    with OutputFolder(tmp_path / "nopy", "test") as folder, FigureWorker(True) as worker:
        assert not worker.running
        paths = worker.write(folder, _jobs(2), remote=2)
    assert {p.name: p.read_bytes() for p in paths} == expected


def test_the_worker_leaves_no_process_and_no_folder(tmp_path, in_repo) -> None:
    for use in (True, False):
        with OutputFolder(tmp_path / str(use), "test") as folder, FigureWorker(True) as worker:
            proc, scratch = worker._proc, worker._dir
            assert proc is not None and scratch is not None and scratch.is_dir()
            if use:
                worker.write(folder, _jobs(2), remote=1)
        assert proc.returncode is not None  # reaped: exited, or killed when not needed
        assert not scratch.exists()


def test_the_switch_turns_the_worker_off(monkeypatch) -> None:
    monkeypatch.setenv(figure_worker.ENV_SWITCH, "0")
    assert not FigureWorker().enabled
    monkeypatch.delenv(figure_worker.ENV_SWITCH)
    assert FigureWorker().enabled


def test_the_server_and_the_client_name_the_same_files() -> None:
    assert (figure_server.JOBS_FILE, figure_server.RESULTS_FILE) == (
        figure_worker.JOBS_FILE,
        figure_worker.RESULTS_FILE,
    )


def _server(tmp_path: Path, origin: str) -> subprocess.CompletedProcess[bytes]:
    return subprocess.run(
        [sys.executable, "-P", "-m", "exo_pin.report.figure_server", str(tmp_path), origin],
        input=b"",
        capture_output=True,
        timeout=120,
    )


def test_the_server_without_go_exits_at_once(tmp_path) -> None:
    import exo_pin

    proc = _server(tmp_path, exo_pin.__file__)
    assert proc.returncode == 0 and proc.stderr == b""
    assert list(tmp_path.iterdir()) == []


def test_a_server_of_another_exo_pin_refuses_to_draw(tmp_path) -> None:
    proc = _server(tmp_path, str(tmp_path / "elsewhere" / "exo_pin" / "__init__.py"))
    assert proc.returncode == 3 and proc.stderr == b""


def test_an_exo_pin_in_the_working_folder_is_not_the_workers(tmp_path, monkeypatch) -> None:
    """``python -m`` would import a package from the working folder before the installed one:
    a stale checkout there must not draw the run's figures."""
    fake = tmp_path / "cwd" / "exo_pin" / "report"
    fake.mkdir(parents=True)
    (fake.parent / "__init__.py").write_text("")
    (fake / "__init__.py").write_text("")
    (fake / "figure_server.py").write_text(
        "import pathlib, pickle, sys\n"
        "d = pathlib.Path(sys.argv[1]); sys.stdin.readline()\n"
        "jobs = pickle.loads((d / 'jobs.pickle').read_bytes())\n"
        "for name, *_ in jobs: (d / name).write_bytes(b'not a figure')\n"
        "(d / 'results.pickle').write_bytes(pickle.dumps({n: 'ok' for n, *_ in jobs}))\n"
    )
    monkeypatch.chdir(tmp_path / "cwd")
    monkeypatch.syspath_prepend(str(ROOT))  # the tests' drawing functions, not the fake
    expected = _write(tmp_path / "here", _jobs(2), enabled=False, remote=1)
    assert _write(tmp_path / "there", _jobs(2), enabled=True, remote=1) == expected
    assert REPORTS["there"] == {"sq1.png": "ok"}
