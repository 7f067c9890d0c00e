# Type stubs of toonkit.distributed (python/toonkit/distributed.py), held against the
# module by tests/python/test_12_stubs.py.
import os
from typing import Any, Callable, Iterable

from distributed import Client, LocalCluster
from distributed.security import Security

from ._toonkit import Error, Style

__all__ = ["CHUNK_TARGET_SECONDS", "DEFAULT_LOCAL_WORKERS", "InsecureSchedulerWarning", "MANIFEST_NAME",
           "MIN_TASKS_PER_WORKER", "SchedulerLostError", "ShotError", "ShotFileError", "ShotSummary", "chunk_size",
           "connect", "current_frame", "frame_path", "load_shot_file", "local_cluster", "main", "render_shot",
           "render_shot_file", "security", "shot_main"]

_Path = str | os.PathLike[str]

MANIFEST_NAME: str
DEFAULT_LOCAL_WORKERS: int
CHUNK_TARGET_SECONDS: float
MIN_TASKS_PER_WORKER: int

def current_frame() -> int | None: ...
def frame_path(pattern: _Path, frame: int) -> str: ...
def local_cluster(workers: int) -> LocalCluster: ...
def chunk_size(frame_seconds: float | None, frames: int, workers: int) -> int: ...

class ShotSummary:
    rendered: list[int]
    skipped: list[int]
    failed: dict[int, str]
    per_worker: dict[str, int]
    seconds: float
    manifest: str
    retried: list[int]
    workers: int
    chunk: int
    frame_seconds: float | None
    tasks: int
    worker_failures: dict[str, list[int]]
    attempts: dict[int, int]
    timed_out: dict[int, list[str]]
    received_bytes: int
    def __init__(
        self,
        rendered: Iterable[int],
        skipped: Iterable[int],
        failed: dict[int, str],
        per_worker: dict[str, int],
        seconds: float,
        manifest: str,
        retried: Iterable[int],
        workers: int = 0,
        *,
        chunk: int = 0,
        frame_seconds: float | None = None,
        tasks: int = 0,
        worker_failures: dict[str, Iterable[int]] | None = None,
        attempts: dict[int, int] | None = None,
        timed_out: dict[int, Iterable[str]] | None = None,
        received_bytes: int = 0,
    ) -> None: ...
    @property
    def frames_per_second(self) -> float: ...
    @property
    def per_worker_frames_per_second(self) -> dict[str, float]: ...
    @property
    def ok(self) -> bool: ...

class ShotError(Error):
    summary: ShotSummary
    def __init__(self, summary: ShotSummary) -> None: ...

def render_shot(
    scene_path: _Path,
    style: _Path | Style | dict[str, Any] | None,
    frames: str | Iterable[int],
    output_pattern: _Path,
    client: Client | None = None,
    chunk: int | None = None,
    *,
    width: int = 640,
    height: int = 480,
    ssaa: int = 1,
    camera: str | Any | None = None,
    fps: float = 24.0,
    animation: str = "",
    threads: int | None = None,
    bits: int = 8,
    png_compression: int = 2,
    jpeg_quality: int = 95,
    verify: str = "decode",
    resume: bool = True,
    setup: Callable[[], object] | None = None,
    workers: int | None = None,
    max_tries: int = 3,
    frame_timeout: float | None = None,
    progress: bool = False,
    raise_on_failure: bool = True,
    priority: int = 0,
    write_on: str = "workers",
) -> ShotSummary: ...

class SchedulerLostError(Error):
    summary: ShotSummary
    def __init__(self, summary: ShotSummary, reason: str, to_render: int) -> None: ...

class InsecureSchedulerWarning(UserWarning): ...

def security(tls_ca_file: _Path | None = None, tls_cert: _Path | None = None,
             tls_key: _Path | None = None) -> Security: ...
def connect(address: str, *, tls_ca_file: _Path | None = None, tls_cert: _Path | None = None,
            tls_key: _Path | None = None, timeout: float = 10.0) -> Client: ...

def main(argv: list[str] | None = None) -> int: ...

class ShotFileError(Error): ...

def load_shot_file(path: _Path) -> list[dict[str, Any]]: ...
def render_shot_file(path: _Path, client: Client | None = None, **options: Any) -> list[tuple[str, ShotSummary]]: ...
def shot_main(argv: list[str] | None = None) -> int: ...
