# Type stubs of the toonkit package (python/toonkit/__init__.py); the
# compiled part's are in _toonkit.pyi. tests/python/test_12_stubs.py holds
# both against the module.
import dataclasses
import os
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

from numpy.typing import ArrayLike

from . import _toonkit as _toonkit
from ._toonkit import (
    Camera as Camera,
    Error as Error,
    Frame as Frame,
    Instance as Instance,
    Light as Light,
    Material as Material,
    Mesh as Mesh,
    MissingFileError as MissingFileError,
    PluginError as PluginError,
    Scene as Scene,
    Style as Style,
    Texture as Texture,
    __version__ as __version__,
    channel_groups as channel_groups,
    channels_of as channels_of,
    compare as compare,
    frame_numbers as frame_numbers,
    plugin_scan_errors as plugin_scan_errors,
    render as render,
)

__all__ = [
    "Camera", "Error", "Frame", "Instance", "Light", "Material", "Mesh", "MissingFileError", "ParamInfo",
    "PluginError", "PluginInfo", "Scene", "Style", "SweepPoint", "Texture", "channel_groups", "channels_of",
    "compare", "frame_numbers", "load_plugin", "plugin", "plugin_scan_errors", "plugins", "register_edge",
    "register_shader", "register_stroke_modifier", "render", "render_sequence", "sweep",
]

_Reads = Sequence[str] | Callable[[dict[str, Any]], Sequence[str]]
_Params = Mapping[str, Any] | None

@dataclasses.dataclass(frozen=True)
class ParamInfo:
    name: str
    type: str
    default: object
    min: float
    max: float
    min_exclusive: bool
    choices: tuple[Any, ...]
    doc: str
    required: bool
    allows_auto: bool = ...
    @classmethod
    def _from_dict(cls, d: Mapping[str, Any]) -> ParamInfo: ...
    def to_dict(self) -> dict[str, Any]: ...

@dataclasses.dataclass(frozen=True)
class PluginInfo:
    name: str
    kind: str
    output: str | None
    path: str
    doc: str
    parameters: tuple[ParamInfo, ...]
    tiled: bool
    @classmethod
    def _from_dict(cls, d: Mapping[str, Any]) -> PluginInfo: ...
    def parameter(self, name: str) -> ParamInfo: ...
    def to_dict(self) -> dict[str, Any]: ...

def plugins() -> list[PluginInfo]: ...
def plugin(name: str) -> PluginInfo: ...
def load_plugin(path: str | os.PathLike[str]) -> PluginInfo: ...
def register_edge(
    name: str, reads: _Reads, fn: Callable[[dict[str, Any], dict[str, Any]], Any], params: _Params = None, doc: str = ""
) -> PluginInfo: ...
def register_shader(
    name: str, reads: _Reads, fn: Callable[[dict[str, Any], dict[str, Any]], Any], params: _Params = None, doc: str = ""
) -> PluginInfo: ...
def register_stroke_modifier(name: str, fn: Callable[[list[dict[str, Any]]], list[dict[str, Any]] | None] | None) -> None: ...
def render_sequence(
    scene: Scene,
    style: Style | dict[str, Any] | None,
    frames: str | Iterable[int],
    fps: float = 24.0,
    animation: str = "",
    **options: Any,
) -> Iterator[Frame]: ...

@dataclasses.dataclass(frozen=True)
class SweepPoint:
    value: object
    precision: float
    recall: float
    f1: float
    chamfer_px: float
    line_pixels: int

def sweep(
    scene: Scene,
    style: Style | dict[str, Any] | None,
    detector: int | str,
    values: Iterable[Any],
    reference: str | os.PathLike[str] | ArrayLike,
    *,
    param: str | None = None,
    tolerance: float = 1.5,
    width: int | None = None,
    height: int | None = None,
    ssaa: int = 1,
    camera: str | Camera | None = None,
    threads: int = 0,
) -> list[SweepPoint]: ...
