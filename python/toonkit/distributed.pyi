# Type stubs of toonkit.distributed (python/toonkit/distributed.py), held against the
# module by tests/python/test_12_stubs.py.
import os
from typing import Any, Callable, Iterable

from distributed import Client, LocalCluster

from ._toonkit import Error, Style

__all__ = ["DEFAULT_LOCAL_WORKERS", "MANIFEST_NAME", "ShotError", "ShotSummary", "current_frame", "frame_path",
           "local_cluster", "main", "render_shot"]

_Path = str | os.PathLike[str]

MANIFEST_NAME: str
DEFAULT_LOCAL_WORKERS: int

def current_frame() -> int | None: ...
def frame_path(pattern: _Path, frame: int) -> str: ...
def local_cluster(workers: int) -> LocalCluster: ...

class ShotSummary:
    rendered: list[int]
    skipped: list[int]
    failed: dict[int, str]
    per_worker: dict[str, int]
    seconds: float
    manifest: str
    retried: list[int]
    workers: int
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
    ) -> None: ...
    @property
    def frames_per_second(self) -> float: ...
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
    raise_on_failure: bool = True,
) -> ShotSummary: ...

def main(argv: list[str] | None = None) -> int: ...
