"""FSM rebuilds while the server runs: one at a time, in a low-priority subprocess, with progress.

A rebuild (``Rebuilder.start``) is a pollable job:

1. the user moves are copied into a private snapshot directory, so saves made while it runs cannot
   mix into it (they need the next rebuild);
2. ``topowrestle fsm build --moves shared/moves --moves SNAPSHOT --out TMP`` runs as a subprocess (its
   own process group, ``nice`` ``rebuild_nice``, one BLAS thread per worker) with ``--progress json``:
   the event loop only reads its progress records (``topowrestle.fsm.progress``, one JSON object per
   line), which become the job's progress (``done`` / ``total``) and its log (their text lines), and
   match ticks keep the CPU first;
3. on success ``install(TMP, dirs)`` loads the new FSM — fresh with respect to the files it was built
   from — and swaps it in for new matches (``GameServer.install_fsm``). Any failure (the build refuses
   a move, times out after ``rebuild_timeout_s``, the file does not load) fails the job with the
   reason and leaves the FSM in use and the user FSM file untouched.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import secrets
import shutil
import signal
import sys
import tempfile
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from pathlib import Path

from topowrestle.editor.library import MoveLibrary
from topowrestle.fsm import progress as build_progress
from topowrestle.match.settings import Settings

#: How many log lines a job keeps (the newest), and how many finished jobs are kept for polling.
LOG_LINES = 200
KEPT_JOBS = 8

#: Loads a built FSM file (built from these move directories) and puts it in service; the move names
#: it offers now. Raises to refuse it.
Install = Callable[[Path, tuple[Path, ...]], Awaitable[list[str]]]


class RebuildError(Exception):
    """A rebuild cannot start: ``code`` ``rebuild_running`` (409) while another one runs."""

    def __init__(self, code: str, message: str, status: int, job: RebuildJob | None = None) -> None:
        super().__init__(message)
        self.code, self.message, self.status, self.job = code, message, status, job


@dataclass
class RebuildJob:
    """One rebuild: ``state`` running → succeeded | failed; ``done``/``total`` moves planned so far."""

    id: str
    started_at: float  # wall clock (s since the epoch)
    state: str = "running"
    done: int = 0
    total: int = 0
    log: list[str] = field(default_factory=list)
    error: str | None = None
    moves: list[str] = field(default_factory=list)  # the catalogue once it succeeded
    user_moves: list[str] = field(default_factory=list)  # the user moves it was built with
    finished_at: float | None = None
    build_error: str | None = None  # the build's own reason when it failed (its ``error`` record)

    def add_line(self, line: str) -> None:
        """Keep one line of text in the log (the newest ``LOG_LINES``)."""
        line = line.rstrip()
        if line:
            self.log.append(line)
            del self.log[:-LOG_LINES]

    def add_output(self, line: str) -> None:
        """One line of the build's output: a progress record (``fsm.progress``) updates the counts and
        is logged as its text; anything else (a warning, a traceback) is logged as it is."""
        record = build_progress.decode(line)
        if record is None:
            self.add_line(line)
            return
        event = record["event"]
        if event == "start":
            self.total = int(record["moves"])
        elif event == "planned":
            self.done, self.total = int(record["done"]), int(record["total"])
        elif event == "error":
            self.build_error = str(record["message"])
        # (the file is written to a temporary path: its name means nothing to the editor)
        self.add_line("wrote the new FSM" if event == "wrote" else build_progress.describe(record))

    def finish(self, error: str | None = None) -> None:
        self.state = "failed" if error else "succeeded"
        self.error = error
        self.finished_at = time.time()
        if error:
            self.add_line(f"failed: {error}")

    def as_dict(self) -> dict:
        """The job as ``GET /api/editor/rebuild`` answers it (shared/protocol.md §10)."""
        end = self.finished_at if self.finished_at is not None else time.time()
        progress = 1.0 if self.state == "succeeded" else (self.done / self.total if self.total else 0.0)
        return {"id": self.id, "state": self.state, "done": self.done, "total": self.total,
                "progress": round(progress, 3), "seconds": round(end - self.started_at, 2), "log": list(self.log),
                "error": self.error, "moves": self.moves, "user_moves": self.user_moves}


class Rebuilder:
    """Runs rebuilds one at a time for a server (see the module docstring)."""

    def __init__(self, settings: Settings, library: MoveLibrary, install: Install) -> None:
        self.settings = settings
        self.library = library
        self.install = install
        self.jobs: dict[str, RebuildJob] = {}
        self.latest: RebuildJob | None = None
        self._task: asyncio.Task | None = None
        self._proc: asyncio.subprocess.Process | None = None

    @property
    def running(self) -> bool:
        return self._task is not None and not self._task.done()

    def start(self) -> RebuildJob:
        """Start a rebuild now; ``RebuildError`` (rebuild_running) while one runs."""
        if self.running:
            raise RebuildError("rebuild_running", "an FSM rebuild is already running: wait for it to finish",
                               409, self.latest)
        job = RebuildJob(secrets.token_urlsafe(6), time.time())
        self.jobs[job.id] = job
        for old in list(self.jobs)[:-KEPT_JOBS]:
            del self.jobs[old]
        self.latest = job
        self._task = asyncio.get_running_loop().create_task(self._run(job), name=f"fsm-rebuild-{job.id}")
        return job

    async def stop(self) -> None:
        """Stop a running rebuild (server shutdown): its processes are killed, its job fails."""
        task = self._task
        if task is not None and not task.done():
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task

    async def _run(self, job: RebuildJob) -> None:
        user_dir = Path(self.settings.user_dir)
        work = None
        try:
            user_dir.mkdir(parents=True, exist_ok=True)
            work = Path(tempfile.mkdtemp(prefix=".rebuild-", dir=user_dir))
            snapshot = work / "moves"
            snapshot.mkdir()
            for name in self.library.user_names():
                shutil.copyfile(self.library.user_dir / f"{name}.json", snapshot / f"{name}.json")
            job.user_moves = sorted(p.stem for p in snapshot.glob("*.json"))
            job.add_line(f"rebuilding the FSM from the built-in moves and {len(job.user_moves)} user move(s)")
            built = work / "fsm.json"
            dirs = (self.library.builtin_dir, snapshot)
            await asyncio.wait_for(self._build(job, dirs, built), self.settings.rebuild_timeout_s)
            job.moves = await self.install(built, dirs)
            job.add_line(f"the FSM is in service: {len(job.moves)} moves offered in new matches")
            job.finish()
        except TimeoutError:
            job.finish(f"the rebuild took longer than rebuild_timeout_s = {self.settings.rebuild_timeout_s:g} s")
        except asyncio.CancelledError:
            job.finish("the server stopped during the rebuild")
            raise
        except Exception as exc:  # any failure fails the job, with its reason, and keeps the old FSM
            job.finish(str(exc) or type(exc).__name__)
        finally:
            self._kill()
            if work is not None:
                shutil.rmtree(work, ignore_errors=True)

    async def _build(self, job: RebuildJob, dirs: tuple[Path, ...], out: Path) -> None:
        command = [sys.executable, "-m", "topowrestle", "fsm", "build", "--out", str(out),
                   "--jobs", str(self.settings.rebuild_jobs), "--progress", "json"]
        for directory in dirs:
            command += ["--moves", str(directory)]
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
               "PYTHONUNBUFFERED": "1"}
        niceness = self.settings.rebuild_nice
        self._proc = await asyncio.create_subprocess_exec(
            *command, stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.STDOUT, env=env,
            start_new_session=True,  # its own process group: a kill reaches the pool workers too
            preexec_fn=(lambda: os.nice(niceness)) if niceness else None)
        assert self._proc.stdout is not None  # (stdout=PIPE)
        async for raw in self._proc.stdout:
            job.add_output(raw.decode(errors="replace"))
        code = await self._proc.wait()
        if code != 0:
            raise RuntimeError(job.build_error or f"the FSM build exited with {code}")

    def _kill(self) -> None:
        proc, self._proc = self._proc, None
        if proc is not None and proc.returncode is None:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(proc.pid, signal.SIGKILL)
