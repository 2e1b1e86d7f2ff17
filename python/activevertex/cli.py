"""The ``activevertex`` command line::

    activevertex reproduce [all|fig1|fig2|fig3|fig4 ...] [--quick] [--out DIR] [--workers N]
                           [--scheduler ADDRESS] [--seed S] [--quiet] [--rerun]
    activevertex run SCENE.toml [--out DIR] [--quiet]
    activevertex --version

``reproduce`` runs the study's figures as members of an ensemble (:mod:`activevertex.ensemble`):
Fig. 1, 2 and 4 side by side on local processes (or on a Dask cluster with ``--scheduler``),
then Fig. 3, which uses Fig. 2's timescales. Each finished figure is recorded in
``DIR/.members``; running the command again skips it (``--rerun`` runs everything again), unless
the package's code changed since (a figure's file records a digest of the package's source and
core library, so results of other code, or of another figure configuration, are never reused). It
writes every ``figN.png``/``figN.json``, ``summary.json`` and ``report.md``. With
``--scheduler`` the workers write the figure files, so ``DIR`` must be on a file system they
share with this process.
"""

from __future__ import annotations

import argparse
import hashlib
import logging
import os
import pathlib
import shlex
import shutil
import sys
import time
from typing import Any

from activevertex import __version__

log = logging.getLogger("activevertex")


def _figure(name: str, out: str, quick: bool, seed: int, workers: int | None, progress: bool = False,
            code: str = "", progress_dir: str | None = None) -> dict[str, Any]:
    """One ensemble member: figure ``name`` into ``out`` (module level so workers can import it).
    ``progress``: the figure's own progress bars (off when figures run side by side); ``code``:
    the :func:`code_digest` it runs with (part of the member's parameters, not used here);
    ``progress_dir``: where its processes report their progress (``activevertex._progress``)."""
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    logging.getLogger("activevertex.progress").setLevel(logging.INFO if progress else logging.WARNING)
    from activevertex import _progress, figures

    saved = {k: os.environ.get(k) for k in (_progress.DIR_ENV, _progress.LABEL_ENV)}
    if progress_dir is not None:  # inherited by the figure's worker processes
        os.environ[_progress.DIR_ENV] = progress_dir
        os.environ[_progress.LABEL_ENV] = name
    try:
        t0 = time.perf_counter()
        result = figures.run(name, out, quick, seed=seed, workers=workers)
        result["wall_seconds"] = round(time.perf_counter() - t0, 1)
        return result
    finally:  # in-process (serial) members leave the environment as it was
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def code_digest() -> str:
    """SHA-256 (16 hex digits) of the package's Python sources and its core library: the code
    a recorded figure came from (its configuration tables included)."""
    root = pathlib.Path(__file__).resolve().parent
    h = hashlib.sha256()
    for f in sorted(p for p in root.rglob("*") if p.suffix in {".py", ".so", ".pyd"} and p.is_file()):
        h.update(f.relative_to(root).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _which(names: list[str]) -> list[str]:
    from activevertex.figures import FIGURES

    if not names or names == ["all"]:
        return list(FIGURES)
    bad = [n for n in names if n not in FIGURES]
    if bad or "all" in names:
        raise SystemExit(f"activevertex reproduce: unknown figure {bad or ['all']}; choose 'all' or any of "
                         f"{', '.join(FIGURES)}")
    return [n for n in FIGURES if n in names]


def reproduce(names: list[str], out: pathlib.Path, quick: bool, *, workers: int | None = None,
              scheduler: str | None = None, seed: int = 0, progress: bool = True, rerun: bool = False,
              command: str = "") -> int:
    """Run the figures, then write ``summary.json`` and ``report.md``; 0 if every figure ran."""
    from activevertex._progress import Watcher
    from activevertex.ensemble import Member, run_ensemble
    from activevertex.report import environment, write_report

    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    members_dir = out / ".members"
    if rerun and members_dir.exists():
        shutil.rmtree(members_dir)
    cores = os.cpu_count() or 1
    workers = cores if workers is None else workers
    if workers < 1:
        raise SystemExit(f"activevertex reproduce: --workers must be >= 1, got {workers}")
    scale = "quick" if quick else "full"
    code = code_digest()

    # Progress: every figure's processes report to progress_dir; one watcher here prints a line
    # per finished task and an overall bar (activevertex._progress).
    progress_dir = members_dir / "progress"
    shutil.rmtree(progress_dir, ignore_errors=True)
    progress_dir.mkdir(parents=True)

    def member(name: str, inner: int) -> Member:
        return Member(_figure, {"name": name, "out": str(out.resolve()), "quick": quick, "seed": seed,
                                "workers": inner, "progress": False, "code": code,
                                "progress_dir": str(progress_dir.resolve())},
                      key=f"{name}-{scale}-seed{seed}")

    # The figures of a phase all start at once (figures.phases: a figure runs after those it reads,
    # figures.AFTER); a parallel figure spreads its own protocols and members over every worker,
    # so the cores stay busy to the end (processes on a local machine; in sequence on a Dask
    # worker, which may not start processes).
    from activevertex.figures import SERIAL
    from activevertex.figures import phases as figure_phases

    phases = [[member(n, 1 if n in SERIAL else workers) for n in phase] for phase in figure_phases(names)]
    results: dict[str, Any] = {}
    failed: dict[str, str] = {}
    watcher = Watcher(progress_dir, enable=progress).start()
    try:
        for phase in phases:
            many = len(phase) > 1 and (workers > 1 or scheduler)
            res = run_ensemble(phase, members_dir, executor=None if many else "serial",
                               workers=len(phase) if many else None, scheduler=scheduler if many else None,
                               retries=0, progress=False)
            for m, r in zip(phase, res.results):
                if r is not None:
                    results[m.params["name"]] = r
            for f in res.failures:
                failed[f.params["name"]] = f.error
                log.error("%s failed: %s", f.params["name"], f.error)
    finally:
        watcher.stop()
    order = [n for n in names if n in results]
    meta = {"quick": quick, "seed": seed, "workers": workers, "scheduler": scheduler, "command": command,
            "wall_seconds": round(time.perf_counter() - t0, 1),
            "figure_seconds": {n: results[n].get("wall_seconds", 0.0) for n in order},
            "environment": environment(), "failed": failed}
    write_report(out, {n: results[n] for n in order}, meta)
    n_yes = sum(f["holds"] for n in order for f in results[n].get("findings", {}).values())
    n_all = sum(len(results[n].get("findings", {})) for n in order)
    log.info("%d of %d findings reproduced; wrote %s/summary.json and %s/report.md in %.0f s",
             n_yes, n_all, out, out, time.perf_counter() - t0)
    return 1 if failed else 0


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="activevertex", description="Active vertex models of tissue.")
    p.add_argument("--version", action="version", version=f"activevertex {__version__}")
    sub = p.add_subparsers(dest="command", metavar="{reproduce,run}")
    r = sub.add_parser("reproduce", help="reproduce the study's figures, summary.json and report.md")
    r.add_argument("figures", nargs="*", default=["all"], help="all (default) or any of fig1 fig2 fig3 fig4")
    r.add_argument("--quick", action="store_true", help="small sizes and ensembles (a few minutes)")
    r.add_argument("--out", default="out", help="output directory (default: out)")
    r.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    r.add_argument("--scheduler", default=None, help="address of a Dask scheduler, e.g. tcp://host:8786")
    r.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    r.add_argument("--rerun", action="store_true", help="run every figure again, even if finished before")
    r.add_argument("--quiet", action="store_true", help="warnings only, no progress bars")
    from activevertex.scene import FORMAT_SUMMARY

    s = sub.add_parser("run", help="run a scene file (see activevertex.scene)", epilog=FORMAT_SUMMARY,
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       description="Run a scene file: a simulation or one of the study's protocols, "
                                   "described in TOML. Sample scenes: examples/scenes/.")
    s.add_argument("scene", help="the scene file (TOML)")
    s.add_argument("--out", default=None, help="output directory (default: the scene's [output] dir)")
    s.add_argument("--quiet", action="store_true", help="warnings only, no progress bar")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``activevertex`` console script."""
    args = _parser().parse_args(argv)
    if args.command is None:
        _parser().print_help()
        return 2
    logging.basicConfig(level=logging.WARNING if args.quiet else logging.INFO, format="%(message)s")
    if args.command == "reproduce":
        command = "activevertex " + shlex.join(sys.argv[1:] if argv is None else argv)
        return reproduce(_which(args.figures), pathlib.Path(args.out), args.quick, workers=args.workers,
                         scheduler=args.scheduler, seed=args.seed, progress=not args.quiet, rerun=args.rerun,
                         command=command)
    from activevertex.scene import SceneError, run_scene

    try:
        run_scene(args.scene, args.out, progress=not args.quiet)
    except SceneError as e:
        print(f"activevertex run: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
