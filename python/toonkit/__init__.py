"""toonkit: cel-shaded (toon) rendering of 3D scenes, scripted from Python.

    import toonkit
    scene = toonkit.Scene.load("scene.gltf")         # or toonkit.Scene.teapot()
    style = toonkit.Style.load("style.json")         # or toonkit.Style({...})
    frame = toonkit.render(scene, style, width=640, height=480, ssaa=2)  # style: or a dict
    frame.image          # numpy (H, W, 4) float32, linear, a view (no copy)
    frame.to_srgb8()     # numpy (H, W, 4) uint8, display-ready (what write() puts in a PNG)
    frame.aov("Z")       # numpy view of one channel
    frame.stats          # dict: stage times, counters, skips, the pass graph
    frame.write("out.png"); frame.write_aovs("out.exr")
    scene.cameras[0].position * 1.3                  # vectors are numpy arrays
    toonkit.plugins()    # list of PluginInfo: name, kind, output, path, doc, parameters, tiled
    toonkit.register_edge("mine", reads=["Z"], fn=lambda ch, p: ...)
    toonkit.compare("ours.png", "ref.png", mode="lines")
    toonkit.sweep(scene, style, "sobel", [0.2, 0.4, 0.8], "lines.png")  # precision, recall, F1 per value

Errors from the library raise toonkit.Error, a ValueError, with exactly the
message the `toonkit` command prints; a file that does not exist raises
toonkit.MissingFileError, both a toonkit.Error and a FileNotFoundError. Bad
values given from Python (a wrong array, an out-of-range camera field) raise
ValueError (TypeError for a wrong type).
"""

import dataclasses as _dataclasses
import numbers as _numbers
import os as _os
import warnings as _warnings

import numpy as _np

from ._toonkit import (  # noqa: F401  (re-exported)
    Camera,
    Error,
    Frame,
    Instance,
    Light,
    Material,
    Mesh,
    MissingFileError,
    PluginError,
    Scene,
    Style,
    Texture,
    __version__,
    channel_groups,
    channels_of,
    compare,
    frame_numbers,
    plugin_scan_errors,
    render,
)
from . import _toonkit

__all__ = [
    "Camera", "Error", "Frame", "Instance", "Light", "Material", "Mesh", "MissingFileError", "ParamInfo",
    "PluginError", "PluginInfo", "Scene", "Style", "SweepPoint", "Texture", "channel_groups", "channels_of",
    "compare", "frame_numbers", "load_plugin", "plugin", "plugin_scan_errors", "plugins", "register_edge",
    "register_shader", "register_stroke_modifier", "render", "render_sequence", "sweep",
]


@_dataclasses.dataclass(frozen=True)
class ParamInfo:
    """One parameter of a plugin, as its table declares it: name, type ('float',
    'int', 'int choice', 'bool', 'enum', 'string', 'path', 'color', 'float list',
    'ramp'), default (None when required), min, max, min_exclusive, choices
    (strings of an enum, integers of an int choice), doc, required, allows_auto (a
    float that also takes "auto": the plugin sets it from the frame)."""

    name: str
    type: str
    default: object
    min: float
    max: float
    min_exclusive: bool
    choices: tuple
    doc: str
    required: bool
    allows_auto: bool = False

    @classmethod
    def _from_dict(cls, d):
        return cls(**dict(d, choices=tuple(d["choices"])))

    def to_dict(self):
        """The parameter as a plain dict of its fields (choices a list)."""
        return dict(_dataclasses.asdict(self), choices=list(self.choices))


@_dataclasses.dataclass(frozen=True)
class PluginInfo:
    """A plugin's description: name, kind ('edge' or 'shader'), output ('image' or
    'lines' for an edge detector, None for a shader), path (the library, or
    '<python>'), doc, parameters (a tuple of ParamInfo), tiled (whether it runs
    per tile). A snapshot: registering or loading plugins later does not change it."""

    name: str
    kind: str
    output: str | None
    path: str
    doc: str
    parameters: tuple
    tiled: bool

    @classmethod
    def _from_dict(cls, d):
        return cls(name=d["name"], kind=d["kind"], output=d.get("output"), path=d["path"], doc=d["doc"],
                   parameters=tuple(ParamInfo._from_dict(p) for p in d["parameters"]), tiled=d["tiled"])

    def parameter(self, name):
        """The ParamInfo named `name`; KeyError listing the parameters when there is none."""
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(f"plugin '{self.name}' has no parameter '{name}'; "
                       f"parameters: {', '.join(p.name for p in self.parameters) or 'none'}")

    def to_dict(self):
        """The description as a plain dict of its fields (no 'output' key for a shader,
        parameters a list of dicts), e.g. for json.dumps."""
        d = {"name": self.name, "kind": self.kind}
        if self.output is not None:
            d["output"] = self.output
        d.update(path=self.path, doc=self.doc, parameters=[p.to_dict() for p in self.parameters], tiled=self.tiled)
        return d

    def __repr__(self):
        kind = self.kind + (", " + self.output if self.output is not None else "")
        names = ", ".join(p.name for p in self.parameters)
        return f"<toonkit plugin '{self.name}' ({kind}) from {self.path}: parameters [{names}]>"


def plugins():
    """Every known plugin, as a list of PluginInfo: the built-in plugin folder,
    TOONKIT_PLUGIN_PATH, the ones loaded by path and the ones registered from
    Python, sorted by name. Files refused while scanning are listed by
    plugin_scan_errors()."""
    return [PluginInfo._from_dict(d) for d in _toonkit.plugins()]


def plugin(name):
    """The PluginInfo of one plugin, by name; KeyError when there is none."""
    known = plugins()
    for info in known:
        if info.name == name:
            return info
    raise KeyError(f"unknown plugin '{name}'; known: {', '.join(p.name for p in known)}")


def load_plugin(path):
    """Loads a plugin library (toonkit_NAME.so) by path and returns its
    PluginInfo. Raises toonkit.Error naming the file when it is not a loadable
    toonkit plugin of this ABI version, or when its name is taken;
    toonkit.MissingFileError (also a FileNotFoundError) when there is no such file."""
    return PluginInfo._from_dict(_toonkit.load_plugin(path))


_TYPE_NAMES = tuple(_toonkit.param_type_names())


def _infer_type(default, choices):
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, _numbers.Integral):
        return "int choice" if choices else "int"
    if isinstance(default, _numbers.Real):
        return "float"
    if isinstance(default, str):
        return "enum" if choices else "string"
    if isinstance(default, (list, tuple)):
        if default and all(isinstance(s, (list, tuple)) and len(s) == 2 for s in default):
            return "ramp"
        return "float list"
    raise ValueError(f"cannot tell a parameter type from the default {default!r}; give 'type'")


def _normalize_params(plugin_name, params):
    """Parameter declarations as the module expects them: a list of dicts with
    every field. `params` maps a name to a default value (the type follows
    from it) or to a dict with any of: type, default, min, max, min_exclusive,
    choices, doc, required."""
    if params is None:
        return []
    if not isinstance(params, dict):
        raise TypeError(f"plugin '{plugin_name}': params must be a dict of name -> default or declaration")
    out = []
    for name, decl in params.items():
        if not isinstance(decl, dict):
            decl = {"default": decl}
        unknown = set(decl) - {"type", "default", "min", "max", "min_exclusive", "choices", "doc", "required"}
        if unknown:
            raise ValueError(f"plugin '{plugin_name}': parameter '{name}': unknown keys {sorted(unknown)}")
        default = decl.get("default")
        if hasattr(default, "tolist"):  # a numpy scalar or array
            default = default.tolist()
        required = bool(decl.get("required", False))
        if default is None and not required:
            raise ValueError(f"plugin '{plugin_name}': parameter '{name}' needs a default or required=True")
        choices = list(decl.get("choices", []))
        ptype = decl.get("type") or _infer_type(default, choices)
        if ptype not in _TYPE_NAMES:
            raise ValueError(f"plugin '{plugin_name}': parameter '{name}': unknown type '{ptype}' "
                             f"(expected one of {', '.join(_TYPE_NAMES)})")
        out.append({
            "name": str(name), "type": ptype, "default": default,
            "min": decl.get("min"), "max": decl.get("max"),
            "min_exclusive": bool(decl.get("min_exclusive", False)),
            "choices": choices, "doc": str(decl.get("doc", "")), "required": required,
        })
    return out


def _register(kind, name, reads, fn, params, doc):
    info, replaced = _toonkit._register_plugin(kind, name, reads, fn, _normalize_params(name, params), doc)
    if replaced:
        # stacklevel 3: the caller of register_edge / register_shader.
        _warnings.warn(f"plugin '{name}': replaces the {kind} plugin registered before under that name from "
                       f"Python (Styles made before keep the parameter values they were checked with)",
                       RuntimeWarning, stacklevel=3)
    return PluginInfo._from_dict(info)


def register_edge(name, reads, fn, params=None, doc=""):
    """Registers an image-space edge detector written in Python; returns its PluginInfo.

    name    the plugin name, used as {"plugin": name, ...} in a style's "edges"
    reads   the channel groups it reads ("Z", "N", "Nv", "albedo", "uv", "id", "A"), or a
            function params -> list of groups (when what it reads depends on a parameter)
    fn      fn(channels, params) -> (H, W) array of edge strengths in [0, 1] (any array of
            numbers: float32 C-contiguous is taken as it is, anything else converted).
            `channels` maps each channel of the groups read ("Z", "N.X", ...) to a read-only
            (H, W) float32 view of the G-buffer (no copy; Z is inf on the background);
            `params` holds the validated parameter values. H and W are the working size:
            the output size times ssaa.
    params  the parameter table: {name: default} or {name: {"default", "min", "max",
            "min_exclusive", "choices", "doc", "type", "required"}}; "choices" with a str
            default make an "enum", with an int default an "int choice" (one of those
            integers); style files are checked against it exactly as for a C++ plugin.
    doc     one line, shown by plugins().

    The registry, style validation and plugins() then treat it like a C++ plugin. It runs
    on the whole frame, not per tile: fn is called once per frame, from the rendering
    thread, holding the GIL (the C++ stages before and after it run on every core). An
    exception raised in fn reaches render()'s caller as toonkit.PluginError naming the
    plugin (the original is its __cause__); a wrong result (shape, not numbers, values
    outside [0, 1]) as a ValueError saying what was expected.

    Registering a name registered from Python before replaces that plugin, with a
    RuntimeWarning (a notebook cell run again); a C++ plugin's name cannot be taken
    (toonkit.Error).
    """
    return _register("edge", name, reads, fn, params, doc)


def register_shader(name, reads, fn, params=None, doc=""):
    """Registers a shader written in Python; returns its PluginInfo.

    Like register_edge, but fn(channels, params) returns the linear fill colour as an
    (H, W, 3) or (H, W, 4) array (alpha, if given, is ignored: the compositor takes
    coverage from the G-buffer's A). Use it as {"shader": {"plugin": name}}.
    """
    return _register("shader", name, reads, fn, params, doc)


def register_stroke_modifier(name, fn):
    """Registers a stroke modifier written in Python, used in a line set's modifiers as
    {"type": "function", "name": name} (docs/design.md, "Line sets").

    fn(strokes) is called once per line set and frame, at its place among the set's
    modifiers, with the set's strokes as Frame.strokes gives them: a list of dicts
    {'points': (N, 2), 'width': (N,), 'color': (N, 3) linear, 'alpha': (N,) float32 arrays,
    'kind', 'detector', 'cap', 'join'}, in output pixels. Edit the arrays in place and
    return None, or return a new list of such dicts (strokes may be added, dropped,
    resampled: 'points', 'width', 'color' and 'alpha' must have the same length). Points it
    moves keep their 3D position and angle for the modifiers after it only while a stroke
    keeps its number of points. It runs from the rendering thread holding the GIL; an
    exception reaches render()'s caller as toonkit.PluginError (the original is its
    __cause__), a wrong result as a ValueError.

    A name registered again replaces the function; fn None removes it. Styles naming it
    are checked when they are made, so register it before building the Style.
    """
    _toonkit._register_stroke_modifier(name, fn)


def render_sequence(scene, style, frames, fps=24.0, animation="", **options):
    """Renders a shot: yields one Frame per frame number, in order.

    `style` is what render() takes: a Style, a dict (parsed once) or None.
    `frames` is an iterable of frame numbers (Blender's: frame N is at N / fps
    seconds on the file's timeline) or a range as the command line takes it
    ('1-240', '1-240:2'). Every animation of the scene plays together, or the
    one `animation` names. `options` are render()'s (width, height, ssaa,
    camera, aovs, ...); aovs=True includes the `motion` group, Blender's
    Vector pass (docs/design.md, "Animation"), which a still does not have.
    The scene itself is not changed: a copy is posed for each frame, and each
    render releases the GIL.

        for n, frame in zip(toonkit.frame_numbers("1-48"), toonkit.render_sequence(scene, style, "1-48")):
            frame.write(f"out/f_{n:04d}.png")
    """
    if not fps > 0:
        raise ValueError(f"fps: expected a positive number, got {fps}")
    numbers = frame_numbers(frames) if isinstance(frames, str) else list(frames)
    if isinstance(style, dict):
        style = Style(style)
    shot = _toonkit._Shot(scene, fps, animation, **options)
    for number in numbers:
        yield shot.render(number, style)


@_dataclasses.dataclass(frozen=True)
class SweepPoint:
    """One value of a parameter sweep (toonkit.sweep) and how the style's lines
    measured against the reference at it: precision, recall, f1 and chamfer_px
    as compare(mode='lines') gives them, and line_pixels, our line pixels (its
    our_line_pixels: pixels of the largest edges.* mask over 0.5)."""

    value: object
    precision: float
    recall: float
    f1: float
    chamfer_px: float
    line_pixels: int


def _edge_detector(edges, detector):
    """The index in `edges` (a style's edge dicts) that `detector` names: an index, or
    the plugin name of exactly one of them."""
    listed = ", ".join(f"{i} '{e['plugin']}'" for i, e in enumerate(edges)) or "none"
    if isinstance(detector, str):
        found = [i for i, e in enumerate(edges) if e["plugin"] == detector]
        if len(found) == 1:
            return found[0]
        if not found:
            raise Error(f"sweep: detector '{detector}': the style has no edge detector of that plugin; "
                        f"its edges: {listed}")
        raise Error(f"sweep: detector '{detector}': the style has {len(found)} edge detectors of that plugin "
                    f"(edges {', '.join(map(str, found))}); give the index of one; its edges: {listed}")
    if isinstance(detector, bool) or not isinstance(detector, _numbers.Integral):
        raise TypeError(f"sweep: detector: expected an index into the style's edges or a plugin name, "
                        f"got {type(detector).__name__}")
    if not 0 <= detector < len(edges):
        raise Error(f"sweep: detector {detector}: no such index in the style's edges "
                    f"({len(edges)} detector{'' if len(edges) == 1 else 's'}: {listed})")
    return int(detector)


def _swept_parameter(info, index, param):
    names = [p.name for p in info.parameters]
    where = f"edges[{index}] ('{info.name}')"
    if param is None:
        for default in ("threshold", "kp"):
            if default in names:
                return default
        raise Error(f"sweep: {where} has no 'threshold' or 'kp' parameter to sweep by default; give param=, "
                    f"one of: {', '.join(names) or 'none (it takes no parameters)'}")
    if param not in names:
        raise Error(f"sweep: {where} has no parameter '{param}'; its parameters: {', '.join(names) or 'none'}")
    return param


def _with_parameter(spec, name, value):
    """The edge dict `spec` with parameter `name` set to `value` (a 'group.key' parameter
    as the nested object a style file writes)."""
    out = dict(spec)
    group, dot, key = name.partition(".")
    if not dot:
        out[name] = value
    else:
        inner = out.get(group)
        out[group] = dict(inner, **{key: value}) if isinstance(inner, dict) else {key: value}
    return out


def _reference_planes(reference):
    """The reference as the named planes compare() takes, and a name for messages."""
    if isinstance(reference, (str, _os.PathLike)):
        return _toonkit._read_image(reference), f"'{_os.fspath(reference)}'"
    if isinstance(reference, (dict, Frame)):
        raise TypeError("sweep: reference: expected a lines image's path or an (H, W) array of line strength, "
                        f"got {type(reference).__name__}")
    strength = _np.asarray(reference)
    if strength.ndim != 2 or strength.dtype.kind not in "biuf":
        raise ValueError("sweep: reference: expected a lines image's path or an (H, W) array of line strength, "
                         f"got an array of shape {strength.shape} and dtype {strength.dtype}")
    # Line strength is what compare() reads from alpha alone (a line pass).
    return {"A": strength}, "the reference array"


def sweep(scene, style, detector, values, reference, *, param=None, tolerance=1.5, width=None, height=None,
          ssaa=1, camera=None, threads=0):
    """Renders a parameter sweep of one edge detector and measures the style's lines
    against a reference lines image at each value: a list of SweepPoint (value,
    precision, recall, f1, chamfer_px, line_pixels), in the order of `values`, for a
    precision-recall curve (examples/sweep_pr_curve.py plots one).

    scene      a Scene
    style      what render() takes: a Style, a dict or None (the default style); not changed
    detector   which of the style's "edges" is swept: its index, or its plugin name when
               exactly one detector of the style has that plugin
    values     an iterable of the values the parameter takes, each passed to the style as
               it is (numbers, or a string such as an enum's value); all of them are checked
               by the style's parameter validation before anything renders
    reference  the reference's lines: the path of a lines image as `toonkit compare` reads
               it (Freestyle's line pass, reference/images/<scene>/lines.png: alpha), or an
               (H, W) array of line strength
    param      the parameter swept; by default the detector's 'threshold' when its plugin
               declares one, else its 'kp' (contour)
    tolerance  the lines metric's match distance in pixels (compare()'s)
    width, height  the output size; by default the reference's, which it must be
    ssaa, camera, threads  as for render()

    Each value renders the whole style with only that parameter changed, and the lines
    measured are toonkit's own masks, the frame's edges.<i>_<plugin> planes combined by
    their maximum (every detector of the style, the swept one and the others), binarized
    at 0.5 by compare(mode='lines'), not the lines drawn in the colour image: a
    detector that draws lines (centre lines, the image-space default, and object-space
    lines) has the coverage its lines get at the line width; one with "thin": false its
    thresholded response, before the compositor widens it. Errors: toonkit.Error for a detector or parameter the style does not have, a
    value the parameter refuses (the style validation's message, naming edges[i].param) and
    a reference of another size than the render; ValueError for a bad tolerance or
    reference array.
    """
    if isinstance(values, (str, bytes)):
        raise TypeError(f"sweep: values: expected an iterable of values, got the string {values!r} "
                        f"(for one value, give a list: [{values!r}])")
    values = list(values)
    if not tolerance > 0:
        raise ValueError(f"sweep: tolerance: expected a distance > 0 in pixels, got {tolerance}")
    if isinstance(style, Style):
        base = style
    elif isinstance(style, dict):
        base = Style(style)
    elif style is None:
        base = Style()
    else:
        raise TypeError(f"sweep: style: expected a toonkit.Style, a dict or None, got {type(style).__name__}")
    spec = base.to_dict()
    edges = spec["edges"]
    index = _edge_detector(edges, detector)
    name = edges[index]["plugin"]
    param = _swept_parameter(plugin(name), index, param)

    # Every value's style first, so a value the parameter refuses stops the sweep before
    # any render; each through the style parser, as a style file would be.
    styles = []
    for value in values:
        swept = dict(spec, edges=[_with_parameter(e, param, value) if i == index else e
                                  for i, e in enumerate(edges)])
        styles.append(Style(swept, source=f"{base.source}, swept: edges[{index}] ('{name}') {param} = {value!r}"))

    ref_planes, ref_name = _reference_planes(reference)
    ref_height, ref_width = next(iter(ref_planes.values())).shape
    width = ref_width if width is None else width
    height = ref_height if height is None else height
    if (width, height) != (ref_width, ref_height):
        raise Error(f"sweep: {ref_name} is {ref_width}x{ref_height} but the render would be {width}x{height}: "
                    f"lines of different sizes cannot be compared (leave width and height out to render at "
                    f"the reference's size)")

    points = []
    for value, swept in zip(values, styles):
        frame = render(scene, swept, width=width, height=height, ssaa=ssaa, camera=camera, threads=threads)
        masks = {c: frame.aov(c) for c in frame.channels if c.startswith("edges.")}
        del frame  # its other buffers go back to the pool for the next value
        m = compare(masks, ref_planes, mode="lines", tolerance=tolerance)
        points.append(SweepPoint(value=value, precision=m["precision"], recall=m["recall"], f1=m["f1"],
                                 chamfer_px=m["chamfer_px"], line_pixels=int(m["our_line_pixels"])))
    return points
