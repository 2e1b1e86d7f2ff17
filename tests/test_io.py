"""activevertex.io: HDF5 trajectories and checkpoints (exact, atomic, checked), VTK, movies."""

import json
import pickle
from datetime import datetime

import activevertex as av
import activevertex.io as avio
import h5py
import numpy as np
import pytest


def explant_sim(seed=3):
    """A free Voronoi explant with noise 0.02 and T1s (and some corner merges)."""
    return av.Simulation(av.Tissue.voronoi(100, seed=1), av.Model(), motility=0.02, seed=seed, t1_length=0.08)


def same_tissue(a, b):
    assert a.vertices.view(np.uint64).tobytes() == b.vertices.view(np.uint64).tobytes()  # bitwise
    assert np.array_equal(a.vertex_ids, b.vertex_ids) and np.array_equal(a.cell_ids, b.cell_ids)
    assert [list(c) for c in a.cells] == [list(c) for c in b.cells]
    assert a.box == b.box


def no_temp_files(directory):
    return [p.name for p in directory.iterdir() if ".tmp" in p.name] == []


def write_frames(path, sim, n=3, steps=300):
    with avio.TrajectoryWriter(path, sim, metadata={"note": "test"}) as w:
        w.append(sim)
        for _ in range(n - 1):
            sim.run_steps(steps)
            w.append(sim)


# ---- trajectories ---------------------------------------------------------------------------
def test_trajectory_round_trip_is_exact_with_changing_vertex_counts(tmp_path):
    sim = explant_sim()
    path = tmp_path / "run.h5"
    written = []
    with avio.TrajectoryWriter(path, sim) as w:
        for _ in range(5):
            written.append((sim.tissue, sim.time, sim.step, sim.counters, sim.cell_motilities()))
            w.append(sim)
            sim.run_steps(400)
    traj = avio.read_trajectory(path)
    assert len(traj) == 5
    assert len({t.n_vertices for t, *_ in written}) > 1  # merges changed the vertex count
    for (t, time, step, counters, mot), got, ctr, data, tt, ss in zip(
            written, traj.frames, traj.counters, traj.cell_data, traj.times, traj.steps):
        same_tissue(t, got)
        assert (tt, ss, ctr) == (time, step, counters)
        np.testing.assert_array_equal(data["motility"], mot)
    assert written[-1][3]["t1"] > 0


def test_periodic_sheared_tissue_and_plain_tissues_round_trip(tmp_path):
    sim = av.Simulation(av.Tissue.voronoi(64, periodic=True, seed=5), av.Model(), motility=0.02, seed=6)
    sim.run_steps(300)
    t0 = sim.tissue
    lx, ly, _ = t0.box
    t1 = t0.with_box((lx, ly, 0.3 * lx))
    path = tmp_path / "p.h5"
    with avio.TrajectoryWriter(path) as w:
        w.append(t0, time=0.75, step=300, cell_data={"q": np.arange(t0.n_cells)})
        w.append(t1, time=1.5, cell_data={"q": -np.arange(t1.n_cells)})
        with pytest.raises(ValueError, match="time is required"):
            w.append(t1)
        with pytest.raises(ValueError, match="the same in every frame"):
            w.append(t1, time=2.0)
    traj = avio.read_trajectory(path)
    same_tissue(traj[0], t0)
    same_tissue(traj[1], t1)
    assert list(traj.steps) == [300, -1] and traj.counters == [None, None]
    assert traj.attrs["simulation"] is None
    np.testing.assert_array_equal(traj.cell_data[0]["q"], np.arange(t0.n_cells))


def test_frames_append_to_a_file_with_a_retired_counter(tmp_path):
    # Files of earlier versions have a `steps_retaken` column, which this version no longer keeps.
    sim = explant_sim()
    path = tmp_path / "old.h5"
    with avio.TrajectoryWriter(path, sim) as w:
        w.append(sim, counters={**sim.counters, "steps_retaken": 2})
    sim.run_steps(10)
    with avio.TrajectoryWriter(path, mode="a") as w:
        w.append(sim)
        with pytest.raises(ValueError, match="counters must have the keys"):
            w.append(sim, counters={**sim.counters, "not_a_counter": 1})
        missing = dict(sim.counters)
        missing.pop("t1")
        with pytest.raises(ValueError, match="counters must have the keys"):
            w.append(sim, counters=missing)
    traj = avio.read_trajectory(path)
    assert traj.counters[0]["steps_retaken"] == 2
    assert traj.counters[1] == sim.counters and "steps_retaken" not in traj.counters[1]


def test_frames_append_to_a_file_without_the_newer_counters(tmp_path):
    # Files of earlier versions lack `t1_flip_flops` and `t1_net`: they gain the columns, unknown
    # in the earlier frames.
    sim = explant_sim()
    sim.run_steps(20)
    path = tmp_path / "old.h5"
    older = {k: v for k, v in sim.counters.items() if k not in ("t1_flip_flops", "t1_net")}
    with avio.TrajectoryWriter(path, sim) as w:
        w.append(sim, counters=older)
    sim.run_steps(10)
    with avio.TrajectoryWriter(path, mode="a") as w:
        w.append(sim)
        w.append(sim)
    traj = avio.read_trajectory(path)
    assert traj.counters[0] == older
    assert traj.counters[1] == traj.counters[2] == sim.counters and "t1_net" in sim.counters
    with h5py.File(path, "r") as f:
        assert json.loads(f.attrs["counter_names"]) == sorted(older) + ["t1_flip_flops", "t1_net"]


def test_schema_attributes(tmp_path):
    sim = explant_sim()
    path = tmp_path / "run.h5"
    write_frames(path, sim, n=2, steps=10)
    with h5py.File(path, "r") as f:
        assert f.attrs["format"] == avio.TRAJECTORY_FORMAT == "activevertex.trajectory"
        assert f.attrs["schema_version"] == avio.SCHEMA_VERSION
        assert f.attrs["package_version"] == av.__version__
        assert f.attrs["seed"] == 3 and f.attrs["dt"] == sim.dt and f.attrs["integrator"] == "euler"
        datetime.fromisoformat(f.attrs["created"])
        assert json.loads(f.attrs["model"]) == {"lam": 1.0, "A0": 1.0, "beta": 0.1, "gamma": -0.74,
                                                "eta": 1.0, "boundary_tension": 0.0}
        assert json.loads(f.attrs["motility"]) == {"type": "Uniform", "m": 0.02}
        assert json.loads(f.attrs["simulation"])["t1_length"] == 0.08
        assert json.loads(f.attrs["metadata"]) == {"note": "test"}
        assert f["frames/time"].shape == (2,) and f["frames/vertex_start"].shape == (3,)
        assert f["frames/counters"].shape == (2, len(json.loads(f.attrs["counter_names"])))
        assert f["frames/vertex_start"][-1] == f["vertices/position"].shape[0]


def test_motility_fields_round_trip_through_json():
    fields = [av.motility.Uniform(0.01),
              av.motility.ExponentialGradient(m0=0.02, length=6.0, origin=(1.5, 0.0)),
              av.motility.Hotspots(centers=[(0.0, 1.0), (2.0, 3.0)], amplitudes=[0.1, 0.2],
                                   sigmas=[1.0, 2.0]),
              av.motility.PerCell({3: 0.1, 1: 0.25})]
    for f in fields:
        d = avio.motility_to_json(f)
        back = avio.motility_from_json(json.loads(json.dumps(d)))
        assert avio.motility_to_json(back) == d and type(back) is type(f)


# ---- atomicity and corrupt files ---------------------------------------------------------------
def test_a_failing_trajectory_write_leaves_the_previous_file_intact(tmp_path, monkeypatch):
    path = tmp_path / "run.h5"
    write_frames(path, explant_sim(), n=2, steps=10)
    before = path.read_bytes()
    calls = {"n": 0}
    real = avio.trajectory._extend

    def failing(ds, v):
        calls["n"] += 1
        if calls["n"] > 12:  # in the middle of the second frame
            raise OSError("disk full (simulated)")
        real(ds, v)

    monkeypatch.setattr(avio.trajectory, "_extend", failing)
    sim = explant_sim()
    with pytest.raises(OSError, match="disk full"), avio.TrajectoryWriter(path, sim) as w:
        w.append(sim)
        w.append(sim)
    assert path.read_bytes() == before and len(avio.read_trajectory(path)) == 2
    assert no_temp_files(tmp_path)


def test_a_failing_checkpoint_write_leaves_the_previous_checkpoint_intact(tmp_path, monkeypatch):
    sim = explant_sim()
    sim.run_steps(50)
    path = tmp_path / "ck.h5"
    avio.save_checkpoint(sim, path)
    sim.run_steps(50)

    def failing(g, t):
        raise OSError("disk full (simulated)")

    monkeypatch.setattr(avio.checkpoint, "_write_tissue", failing)
    with pytest.raises(OSError, match="disk full"):
        avio.save_checkpoint(sim, path)
    assert avio.load_checkpoint(path).step == 50
    assert no_temp_files(tmp_path)


def test_garbage_truncated_and_foreign_files_get_clear_errors(tmp_path):
    good = tmp_path / "run.h5"
    write_frames(good, explant_sim(), n=3, steps=10)
    garbage = tmp_path / "garbage.h5"
    garbage.write_bytes(np.random.default_rng(0).bytes(5000))
    truncated = tmp_path / "truncated.h5"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f["x"] = [1, 2, 3]
    for p, what in ((garbage, "not a readable HDF5"), (truncated, "truncated"),
                    (foreign, "not an activevertex.trajectory file")):
        with pytest.raises(avio.FileFormatError, match=what) as e:
            avio.read_trajectory(p)
        assert p.name in str(e.value) and isinstance(e.value, ValueError)
    with pytest.raises(FileNotFoundError, match="missing.h5"):
        avio.read_trajectory(tmp_path / "missing.h5")
    with pytest.raises(avio.FileFormatError, match="not an activevertex.checkpoint"):
        avio.load_checkpoint(good)


def test_silently_changed_bytes_fail_the_checksums(tmp_path):
    sim = explant_sim()
    sim.run_steps(20)
    ck, traj = tmp_path / "ck.h5", tmp_path / "run.h5"
    avio.save_checkpoint(sim, ck)
    write_frames(traj, explant_sim(), n=2, steps=10)
    for p, old, new in ((ck, b'"dt": 0.0025', b'"dt": 0.0026'), (traj, b'"m": 0.02', b'"m": 0.03')):
        raw = p.read_bytes()
        assert raw.count(old) == 1
        p.write_bytes(raw.replace(old, new))
    with pytest.raises(avio.FileFormatError, match="ck.h5: corrupt checkpoint.*sha256"):
        avio.load_checkpoint(ck)
    with pytest.raises(avio.FileFormatError, match="run.h5: corrupt trajectory.*sha256"):
        avio.read_trajectory(traj)


def test_newer_schema_and_inconsistent_datasets_are_refused(tmp_path):
    path = tmp_path / "run.h5"
    write_frames(path, explant_sim(), n=2, steps=10)
    with h5py.File(path, "a") as f:
        f.attrs["schema_version"] = avio.SCHEMA_VERSION + 1
    with pytest.raises(avio.FileFormatError, match="upgrade activevertex"):
        avio.read_trajectory(path)
    write_frames(path, explant_sim(), n=2, steps=10)
    with h5py.File(path, "a") as f:
        f["vertices/id"].resize((f["vertices/id"].shape[0] - 1,))
    with pytest.raises(avio.FileFormatError, match="vertices/\\* do not match"):
        avio.read_trajectory(path)


# ---- checkpoints --------------------------------------------------------------------------
def test_checkpoint_resumes_bitwise(tmp_path):
    full = explant_sim()
    full.run_steps(2000)
    half = explant_sim()
    half.run_steps(1000)
    avio.save_checkpoint(half, tmp_path / "ck.h5")
    del half
    resumed = avio.load_checkpoint(tmp_path / "ck.h5")
    assert resumed.step == 1000
    resumed.run_steps(1000)
    same_tissue(full.tissue, resumed.tissue)
    assert full.counters == resumed.counters and full.t1_count > 100
    # The net T1 count continues exactly: the checkpoint keeps the T1s a reversal would pair.
    assert full.counters["t1_flip_flops"] > 0 and resumed.counters["t1_net"] == full.counters["t1_net"]
    assert resumed.time == full.time


def test_checkpoint_keeps_the_vertex_id_counter_exactly(tmp_path):
    # A tissue whose highest-id vertex was removed before the run: its counter of new vertex
    # ids is above its largest id + 1 (ids are never reused). The old reconstruction from the
    # initial tissue's largest id and the T2 count missed this, so the T2 after the resume gave
    # the new vertex another id (and, through the id-keyed noise, another trajectory).
    t = av.Tissue.voronoi(100, periodic=True, seed=9, relax=0)  # one triangle of area 0.149
    vids, cids = t.vertex_ids, t.cell_ids
    gap = av.Tissue(t._mesh.with_ids([int(i) for i in vids], [int(i) for i in cids], int(vids.max()) + 4))
    assert gap.next_vertex_id == int(vids.max()) + 4 and np.array_equal(gap.vertex_ids, vids)
    heuristic = max(int(gap.vertex_ids.max()) + 1 + 0, int(gap.vertex_ids.max()) + 1)
    assert heuristic != gap.next_vertex_id

    def make():
        return av.Simulation(gap, av.Model(), motility=0.01, seed=4, t2_area=0.3)

    full = make()
    full.run_steps(200)
    assert full.t2_count >= 1 and int(vids.max()) + 4 in set(full.tissue.vertex_ids.tolist())
    half = make()
    avio.save_checkpoint(half, tmp_path / "ck.h5")  # before the T2
    resumed = avio.load_checkpoint(tmp_path / "ck.h5")
    assert resumed.tissue.next_vertex_id == gap.next_vertex_id
    resumed.run_steps(200)
    same_tissue(full.tissue, resumed.tissue)
    assert full.counters == resumed.counters
    assert full.tissue.next_vertex_id == resumed.tissue.next_vertex_id == int(vids.max()) + 4 + full.t2_count
    # The same through Simulation.state()/from_state() and through pickling a Tissue.
    again = av.Simulation.from_state(make().state())
    again.run_steps(200)
    same_tissue(full.tissue, again.tissue)
    assert pickle.loads(pickle.dumps(gap)).next_vertex_id == gap.next_vertex_id
    with pytest.raises(ValueError, match="next_vertex_id"):
        t._mesh.with_ids([int(i) for i in vids], [int(i) for i in cids], int(vids.max()))


def test_checkpoint_keeps_clamps_forces_and_refuses_an_active_shear(tmp_path):
    def make():
        sim = explant_sim(seed=9)
        ids = sim.tissue.vertex_ids
        sim.clamp(ids[:5])
        sim.set_external_forces(ids[10:12], [[0.1, 0.0], [0.0, -0.1]])
        sim.set_body_force(0.01, 0.5, tau_on=0.5, tau_off=0.5)
        return sim

    full = make()
    full.run_steps(1200)
    half = make()
    half.run_steps(600)
    avio.save_checkpoint(half, tmp_path / "ck.h5")
    resumed = avio.load_checkpoint(tmp_path / "ck.h5", threads=1)
    resumed.run_steps(600)
    same_tissue(full.tissue, resumed.tissue)
    assert full.counters == resumed.counters
    half.set_shear("clamped", amplitude=0.05, omega=1.0)
    with pytest.raises(ValueError, match="active shear protocol"):
        avio.save_checkpoint(half, tmp_path / "ck2.h5")
    assert not (tmp_path / "ck2.h5").exists()


def test_killed_run_resumes_to_the_bitwise_same_result(tmp_path):
    ref = explant_sim()
    avio.run_with_checkpoints(ref, 5.0, tmp_path / "ref.h5", every=1.0, trajectory=tmp_path / "ref_traj.h5",
                              record_every=0.5)

    class Killed(Exception):
        pass

    def kill_at_second_checkpoint(sim):
        if sim.step == 800:
            raise Killed

    ck, traj = tmp_path / "ck.h5", tmp_path / "traj.h5"
    with pytest.raises(Killed):
        avio.run_with_checkpoints(explant_sim(), 5.0, ck, every=1.0, trajectory=traj, record_every=0.5,
                                  callback=kill_at_second_checkpoint)
    assert avio.load_checkpoint(ck).step == 800
    with pytest.raises(ValueError, match="different run.*seed"):
        avio.run_with_checkpoints(explant_sim(seed=4), 5.0, ck, every=1.0)
    sim = avio.run_with_checkpoints(explant_sim(), 5.0, ck, every=1.0, trajectory=traj, record_every=0.5)
    assert sim.step == ref.step == 2000
    same_tissue(ref.tissue, sim.tissue)
    assert ref.counters == sim.counters
    a, b = avio.read_trajectory(tmp_path / "ref_traj.h5"), avio.read_trajectory(traj)
    assert list(a.steps) == list(b.steps) == list(range(0, 2001, 200))
    for x, y in zip(a, b):
        same_tissue(x, y)
    again = avio.run_with_checkpoints(explant_sim(), 5.0, ck, every=1.0)  # finished: returns at once
    same_tissue(again.tissue, ref.tissue)


# ---- VTK and movies -------------------------------------------------------------------------
@pytest.mark.parametrize("periodic", [False, True])
def test_vtk_frame_reads_back_with_every_cell(tmp_path, periodic):
    meshio = pytest.importorskip("meshio")
    t = av.Tissue.voronoi(64, periodic=periodic, seed=2)
    path = tmp_path / "frame.vtu"
    mot = np.linspace(0.0, 0.02, t.n_cells)
    avio.to_vtk(t, path, cell_data={"motility": mot})
    m = meshio.read(path)
    assert sum(len(b.data) for b in m.cells) == t.n_cells
    assert {b.type for b in m.cells} == {"polygon"}
    ids = np.concatenate(m.cell_data["id"])
    order = np.argsort(ids)
    assert np.array_equal(ids[order], np.sort(t.cell_ids))
    by_id = np.argsort(t.cell_ids)
    np.testing.assert_allclose(np.concatenate(m.cell_data["area"])[order], t.areas()[by_id], rtol=1e-12)
    np.testing.assert_array_equal(np.concatenate(m.cell_data["motility"])[order], mot[by_id])
    with pytest.raises(ValueError, match="one value per cell"):
        avio.to_vtk(t, path, cell_data={"bad": [1.0, 2.0]})


@pytest.mark.parametrize("periodic", [False, True])
def test_vtk_time_series_lists_every_frame_and_each_reads_back(tmp_path, periodic):
    import xml.etree.ElementTree as ET

    meshio = pytest.importorskip("meshio")
    sim = av.Simulation(av.Tissue.voronoi(40, periodic=periodic, seed=1), av.Model(), motility=0.02, seed=2,
                        t1_length=0.2)
    traj_path = tmp_path / "run.h5"
    write_frames(traj_path, sim, n=4, steps=150)
    traj = avio.read_trajectory(traj_path)
    index = avio.to_vtk_series(traj_path, tmp_path / "series" / "run.pvd")
    assert index == tmp_path / "series" / "run.pvd"
    root = ET.parse(index).getroot()
    assert root.get("type") == "Collection"
    sets = root.findall("./Collection/DataSet")
    assert [float(d.get("timestep")) for d in sets] == list(traj.times)  # every frame, its exact time
    assert len({d.get("file") for d in sets}) == len(traj)
    for d, t, data in zip(sets, traj.frames, traj.cell_data):
        m = meshio.read(index.parent / d.get("file"))
        assert sum(len(b.data) for b in m.cells) == t.n_cells
        ids = np.concatenate(m.cell_data["id"])
        order, by_id = np.argsort(ids), np.argsort(t.cell_ids)
        np.testing.assert_array_equal(ids[order], t.cell_ids[by_id])
        np.testing.assert_allclose(np.concatenate(m.cell_data["area"])[order], t.areas()[by_id], rtol=1e-12)
        np.testing.assert_array_equal(np.concatenate(m.cell_data["motility"])[order], data["motility"][by_id])
    assert no_temp_files(tmp_path / "series") and no_temp_files(tmp_path / "series" / "run")
    with pytest.raises(ValueError, match=r"\.pvd"):
        avio.to_vtk_series(traj, tmp_path / "run.vtu")


def test_gif_movie_is_written(tmp_path):
    pil = pytest.importorskip("PIL.Image")
    sim = av.Simulation(av.Tissue.voronoi(40, seed=1), av.Model(),
                        motility=av.motility.ExponentialGradient(m0=0.02, length=3.0), seed=1)
    path = tmp_path / "run.h5"
    write_frames(path, sim, n=4, steps=100)
    gif = tmp_path / "run.gif"
    avio.write_movie(path, gif, fps=5, color_by="motility")
    with pil.open(gif) as im:
        assert im.format == "GIF" and im.n_frames == 4
    avio.write_movie(avio.read_trajectory(path).frames, tmp_path / "area.gif", color_by="shape_index")
    assert (tmp_path / "area.gif").stat().st_size > 0
    with pytest.raises(ValueError, match="color_by"):
        avio.write_movie(path, tmp_path / "x.gif", color_by="nonsense")
    assert no_temp_files(tmp_path)
