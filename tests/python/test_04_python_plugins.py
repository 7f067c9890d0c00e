"""Plugins written in Python: registered next to the C++ ones, validated by
the same style parser, handed the G-buffer as read-only views, and their
results and failures checked. Includes the paper's contour filter in numpy
against the C++ `contour` plugin."""

import itertools
import re

import numpy as np
import pytest

import toonkit

W, H = 96, 72
_names = itertools.count()


def fresh(prefix):
    """A new plugin name for each test (registering a name again replaces the plugin)."""
    return f"{prefix}_{next(_names)}"


def edge_style(name, **params):
    return toonkit.Style({"shader": {"plugin": "toon"}, "edges": [dict(plugin=name, **params)]})


# The paper's contour filter (Phase 2), on a plane with its border extended:
#   g = 0.125 (|A-x| + 2|B-x| + |C-x| + 2|D-x| + 2|E-x| + |F-x| + 2|G-x| + |H-x|)
#   p = ((gmax - gmin) / kp)^2 over the 3x3 neighbourhood of g, clamped to [0, 1]
# with A B C / D x E / F G H the neighbourhood of x. Sums in the order of
# core's kernel (diagonals, then sides), in float32.
def neighbours(a):
    p = np.pad(a, 1, mode="edge")
    h, w = a.shape
    return lambda dy, dx: p[1 + dy:1 + dy + h, 1 + dx:1 + dx + w]


def contour_numpy(src, kp):
    src = src.astype(np.float32)
    n = neighbours(src)
    x = src
    diagonal = np.abs(n(-1, -1) - x) + np.abs(n(-1, 1) - x) + np.abs(n(1, -1) - x) + np.abs(n(1, 1) - x)
    side = np.abs(n(-1, 0) - x) + np.abs(n(0, -1) - x) + np.abs(n(0, 1) - x) + np.abs(n(1, 0) - x)
    g = np.float32(0.125) * (diagonal + np.float32(2.0) * side)
    ng = neighbours(g)
    around = [ng(dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1)]
    gmin, gmax = np.minimum.reduce(around), np.maximum.reduce(around)
    q = (gmax - gmin) * (np.float32(1.0) / np.float32(kp))
    return np.minimum(q * q, np.float32(1.0))


def log_depth(z):
    """edge_source.cpp's ln Z, operation for operation in float32 (Cephes' logf:
    z = 2^e m, m in [sqrt(1/2), sqrt(2)), a polynomial in f = m - 1, e ln 2 in
    two parts), so the twin matches the C++ kernel bit for bit rather than to
    the 1-2 ulp the kernel is from a correctly rounded log."""
    f32 = np.float32
    bits = np.clip(np.asarray(z, dtype=np.float32).view(np.int32), 0x00800000, 0x7f7fffff).astype(np.uint32)
    m1 = ((bits & np.uint32(0x007fffff)) | np.uint32(0x3f800000)).view(np.float32)
    hi = (m1 > f32(1.41421356)).astype(np.uint32)
    m = (m1.view(np.uint32) - (hi << np.uint32(23))).view(np.float32)
    e = ((bits >> np.uint32(23)).astype(np.int32) - 127 + hi.astype(np.int32)).astype(np.float32)
    f = m - f32(1.0)
    f2 = f * f
    p = np.full_like(f, f32(7.0376836292e-2))
    for c in (-1.1514610310e-1, 1.1676998740e-1, -1.2420140846e-1, 1.4249322787e-1, -1.6668057665e-1,
              2.0000714765e-1, -2.4999993993e-1, 3.3333331174e-1):
        p = p * f + f32(c)
    y = p * f * f2
    y = y + f32(-2.12194440e-4) * e
    y = y + f32(-0.5) * f2
    ln = (f + y) + f32(0.693359375) * e
    return np.where(np.isnan(z), z, ln).astype(np.float32)


def contour_source(channels, source):
    """contour.cpp's source handling (edge_source.h): Z as ln Z (log_depth) with
    the background at ln(FLT_MAX); a normal as its grey 0.3 X + 0.59 Y + 0.11 Z."""
    if source == "Z":
        return log_depth(channels["Z"])
    x, y, z = (channels[f"{source}.{c}"] for c in "XYZ")
    return np.float32(0.3) * x + np.float32(0.59) * y + np.float32(0.11) * z


def contour_plugin_fn(channels, params):
    p = contour_numpy(contour_source(channels, params["source"]), params["kp"])
    p[np.isinf(channels["Z"])] = 0.0  # 0 on the background, like every C++ edge plugin
    return p


# The paper's Sobel operator as the `sobel` plugin computes it (filters.cpp's
# separable passes, in the same order, in float32, on planes with their
# border extended): per channel a vertical pass s (smoothing) and d
# (differencing), then gx and gy across; the strength is the largest |gx| +
# |gy| (l1) or sqrt(gx^2 + gy^2) (l2) over the channels, over 12 for the 5x5
# kernel, and an edge is strength >= 4 * threshold on a surface pixel.
def sobel_strength(planes, size, l2):
    f32 = np.float32
    pad = size // 2
    strength = None
    for plane in planes:
        p = np.pad(plane.astype(np.float32), pad, mode="edge")
        h, w = plane.shape
        rows = [p[k:k + h, :] for k in range(size)]  # rows y - pad .. y + pad
        if size == 3:
            s = rows[0] + f32(2.0) * rows[1] + rows[2]
            d = rows[0] - rows[2]
        else:
            s = rows[0] + f32(4.0) * (rows[1] + rows[3]) + f32(6.0) * rows[2] + rows[4]
            d = (rows[0] - rows[4]) + f32(2.0) * (rows[1] - rows[3])
        sc = [s[:, k:k + w] for k in range(size)]  # columns x - pad .. x + pad
        dc = [d[:, k:k + w] for k in range(size)]
        if size == 3:
            gx = sc[0] - sc[2]
            gy = dc[0] + f32(2.0) * dc[1] + dc[2]
        else:
            gx = (sc[0] - sc[4]) + f32(2.0) * (sc[1] - sc[3])
            gy = dc[0] + f32(4.0) * (dc[1] + dc[3]) + f32(6.0) * dc[2] + dc[4]
        g = np.sqrt(gx * gx + gy * gy) if l2 else np.abs(gx) + np.abs(gy)
        strength = g if strength is None else np.maximum(strength, g)
    return f32(1.0 / 12.0) * strength if size == 5 else strength


def sobel_plugin_fn(channels, params):
    source = params["source"]
    planes = [log_depth(channels["Z"])] if source == "Z" else [channels[f"{source}.{c}"] for c in "XYZ"]
    strength = sobel_strength(planes, params["size"], params["magnitude"] == "l2")
    limit = np.float32(params["threshold"]) * np.float32(4.0)
    return ((strength >= limit) & (channels["Z"] < np.inf)).astype(np.float32)


SOBEL_PARAMS = {"size": {"default": 3, "choices": [3, 5]}, "source": {"default": "Nv", "choices": ["Z", "Nv", "N"]},
                "magnitude": {"default": "l1", "choices": ["l1", "l2"]},
                "threshold": {"default": 0.25, "min": 0.0, "max": 100.0, "min_exclusive": True}}


def sobel_reads(params):
    return ["Z"] if params["source"] == "Z" else ["Z", params["source"]]


@pytest.mark.parametrize("source", ["Z", "Nv"])
def test01_numpy_contour_agrees_with_the_cpp_plugin(teapot, source):
    # The C++ plugin on the teapot, its input channels and its mask from one frame
    # (the paper's p: "thin": false, the mask the twin computes).
    style = toonkit.Style({"shader": {"plugin": "toon"},
                           "edges": [{"plugin": "contour", "source": source, "kp": 0.2, "thin": False}]})
    frame = toonkit.render(teapot, style, width=W, height=H, aovs=["Z", "Nv"])
    cpp = frame.aov("edges.0_contour")
    ours = contour_plugin_fn(frame.aovs, {"source": source, "kp": 0.2})
    assert np.count_nonzero(cpp) > 50  # there are edges to agree on
    # Float precision: p lies in [0, 1], where one float32 ulp is at most eps
    # (the C++ kernels are vectorized, numpy's are not; sums can round apart).
    np.testing.assert_allclose(ours, cpp, rtol=0, atol=np.finfo(np.float32).eps)


def test02_the_python_twin_as_a_plugin_agrees_too(teapot):
    name = fresh("contour_py")
    toonkit.register_edge(name, reads=lambda p: ["Z", p["source"]] if p["source"] != "Z" else ["Z"],
                          fn=contour_plugin_fn,
                          params={"kp": {"default": 0.2, "min": 0.0, "max": 1.0, "min_exclusive": True},
                                  "source": {"default": "Z", "choices": ["Z", "Nv", "N"]}},
                          doc="the paper's contour filter in numpy")
    style = toonkit.Style({"shader": {"plugin": "toon"},
                           "edges": [{"plugin": "contour", "source": "Nv", "kp": 0.3, "thin": False},
                                     {"plugin": name, "source": "Nv", "kp": 0.3}]})
    frame = toonkit.render(teapot, style, width=W, height=H)
    cpp, py = frame.aov("edges.0_contour"), frame.aov(f"edges.1_{name}")
    assert np.count_nonzero(cpp) > 50
    np.testing.assert_allclose(py, cpp, rtol=0, atol=np.finfo(np.float32).eps)


def test03_registered_plugin_is_listed_like_a_cpp_one():
    name = fresh("listed")
    info = toonkit.register_edge(name, reads=["Z"], fn=lambda ch, p: np.zeros_like(ch["Z"]),
                                 params={"gain": 0.5, "steps": 3, "mode": {"default": "a", "choices": ["a", "b"]},
                                         "tint": {"default": [1, 0, 0], "type": "color"}},
                                 doc="listed")
    assert info.name == name and info.kind == "edge" and info.output == "image" and info.path == "<python>"
    assert info.tiled is False
    params = {p.name: p for p in info.parameters}
    assert params["gain"].type == "float" and params["gain"].default == 0.5
    assert params["steps"].type == "int" and params["mode"].type == "enum"
    assert params["tint"].type == "color" and params["tint"].default == [1.0, 0.0, 0.0]
    assert toonkit.plugin(name) == info
    assert name in [p.name for p in toonkit.plugins()]
    assert repr(info) == f"<toonkit plugin '{name}' (edge, image) from <python>: parameters [gain, steps, mode, tint]>"


def test04_style_validation_uses_the_python_parameter_table():
    name = fresh("validated")
    toonkit.register_edge(name, reads=["Z"], fn=lambda ch, p: np.zeros_like(ch["Z"]),
                          params={"gain": {"default": 0.5, "min": 0.0, "max": 1.0}})
    with pytest.raises(toonkit.Error, match=r"edges\[0\]: unknown key 'gian' \(did you mean 'gain'\?\)"):
        edge_style(name, gian=0.3)
    with pytest.raises(toonkit.Error, match=r"edges\[0\]\.gain"):
        edge_style(name, gain=2.0)


def test05_fn_gets_read_only_views_at_working_size_and_the_params(teapot):
    name = fresh("probe")
    seen = {}

    def fn(channels, params):
        seen["names"] = sorted(channels)
        seen["shape"] = channels["Z"].shape
        seen["dtype"] = channels["Z"].dtype
        seen["writeable"] = channels["N.X"].flags.writeable
        seen["params"] = dict(params)
        return np.zeros(channels["Z"].shape, np.float32)

    toonkit.register_edge(name, reads=["Z", "N"], fn=fn, params={"gain": 0.5, "label": "x"})
    toonkit.render(teapot, edge_style(name, gain=0.25), width=W, height=H, ssaa=2)
    assert seen["names"] == ["N.X", "N.Y", "N.Z", "Z"]
    assert seen["shape"] == (2 * H, 2 * W) and seen["dtype"] == np.float32
    assert seen["writeable"] is False
    assert seen["params"] == {"gain": 0.25, "label": "x"}


def test06_the_result_lands_in_the_frame(teapot):
    name = fresh("ramp")
    pattern = np.linspace(0.0, 1.0, W * H, dtype=np.float32).reshape(H, W)
    toonkit.register_edge(name, reads=["Z"], fn=lambda ch, p: pattern)
    frame = toonkit.render(teapot, edge_style(name), width=W, height=H)
    assert np.array_equal(frame.aov(f"edges.0_{name}"), pattern)
    assert {"name": f"edge[0]:{name}", "reads": ["Z"], "writes": [f"edges.0_{name}"], "ran": True,
            "skipped_because": ""} in frame.stats["graph"]


def test07_an_exception_in_fn_names_the_plugin(teapot):
    name = fresh("broken")
    toonkit.register_edge(name, reads=["Z"], fn=lambda ch, p: 1 / 0)
    with pytest.raises(toonkit.PluginError, match=f"plugin '{name}': detect failed: ZeroDivisionError") as info:
        toonkit.render(teapot, edge_style(name), width=W, height=H)
    assert isinstance(info.value, toonkit.Error)
    assert isinstance(info.value.__cause__, ZeroDivisionError)


def test08_writing_to_an_input_fails_in_fn(teapot):
    name = fresh("writer")

    def fn(channels, params):
        channels["Z"][0, 0] = 0.0
        return np.zeros_like(channels["Z"])

    toonkit.register_edge(name, reads=["Z"], fn=fn)
    with pytest.raises(toonkit.PluginError, match="read-only") as info:
        toonkit.render(teapot, edge_style(name), width=W, height=H)
    assert isinstance(info.value.__cause__, ValueError)


@pytest.mark.parametrize("make, fragment", [
    (lambda z: np.zeros((H, W + 1), np.float32), r"got a float32 array of shape \(72, 97\)"),
    (lambda z: np.zeros((H, W, 1), np.float64), r"got a float64 array of shape \(72, 96, 1\)"),
    (lambda z: None, "got a NoneType"),
    (lambda z: np.full(z.shape, "x"), "got a <U1 array"),
    (lambda z: np.full(z.shape, 1.5, np.float32), r"must lie in \[0, 1\], got values in \[1.5"),
    (lambda z: np.full(z.shape, np.nan, np.float32), "non-finite"),
])
def test09_a_wrong_result_is_a_value_error_saying_what_was_expected(teapot, make, fragment):
    name = fresh("wrong")
    toonkit.register_edge(name, reads=["Z"], fn=lambda ch, p: make(ch["Z"]))
    with pytest.raises(ValueError, match=f"plugin '{name}'") as info:
        toonkit.render(teapot, edge_style(name), width=W, height=H)
    message = str(info.value)
    assert "expected an array of numbers of shape (72, 96)" in message or "[0, 1]" in message
    assert re.search(fragment, message), message


def test10_registration_errors():
    with pytest.raises(toonkit.Error, match="two plugins named 'sobel'"):
        toonkit.register_edge("sobel", reads=["Z"], fn=lambda ch, p: None)
    with pytest.raises(ValueError, match="unknown channel group 'depth'"):
        toonkit.register_edge(fresh("bad"), reads=["depth"], fn=lambda ch, p: None)
    with pytest.raises(TypeError, match="callable"):
        toonkit.register_edge(fresh("bad"), reads=["Z"], fn=42)
    with pytest.raises(ValueError, match="outside the range"):
        toonkit.register_edge(fresh("bad"), reads=["Z"], fn=print, params={"k": {"default": 2.0, "max": 1.0}})
    with pytest.raises(ValueError, match="not one of its choices"):
        toonkit.register_edge(fresh("bad"), reads=["Z"], fn=print, params={"m": {"default": "c", "choices": ["a"]}})
    with pytest.raises(ValueError, match="cannot be named 'plugin'"):
        toonkit.register_edge(fresh("bad"), reads=["Z"], fn=print, params={"plugin": 1})


def test11_a_python_shader_fills_the_covered_pixels(teapot):
    name = fresh("orange")
    colour = np.array([1.0, 0.5, 0.0], np.float32)

    def fn(channels, params):
        out = np.zeros(channels["A"].shape + (3,), np.float32)
        out[:] = colour * np.float32(params["gain"])
        return out

    info = toonkit.register_shader(name, reads=["A"], fn=fn, params={"gain": 1.0})
    assert info.kind == "shader" and info.output is None
    frame = toonkit.render(teapot, toonkit.Style({"shader": {"plugin": name}, "edges": []}), width=W, height=H)
    covered = frame.aov("A") == 1.0
    assert covered.sum() > 100
    assert np.array_equal(frame.image[covered][:, :3], np.tile(colour, (int(covered.sum()), 1)))
    assert np.all(frame.image[frame.aov("A") == 0.0] == 1.0)  # the white background


def test12_a_shader_with_a_wrong_shape(teapot):
    name = fresh("flat_wrong")
    toonkit.register_shader(name, reads=["A"], fn=lambda ch, p: np.zeros(ch["A"].shape + (2,), np.float32))
    with pytest.raises(ValueError, match=r"shape \(72, 96, 3\) or \(72, 96, 4\), got a float32 array of shape "
                                         r"\(72, 96, 2\)"):
        toonkit.render(teapot, toonkit.Style({"shader": {"plugin": name}}), width=W, height=H)


def test13_an_int_choice_is_declared_listed_and_validated(teapot):
    name = fresh("int_choice")
    seen = []
    info = toonkit.register_edge(name, reads=["Z"], fn=lambda ch, p: seen.append(p["size"]) or np.zeros_like(ch["Z"]),
                                 params={"size": {"default": 3, "choices": [3, 5]}})
    size = info.parameter("size")
    assert size.type == "int choice" and size.choices == (3, 5) and size.default == 3
    style = {"shader": {"plugin": "flat"}, "edges": [{"plugin": name, "size": 5}]}
    toonkit.render(teapot, toonkit.Style(style), width=W, height=H)
    assert seen == [5]
    style["edges"][0]["size"] = 4
    with pytest.raises(toonkit.Error, match=r"edges\[0\]\.size: 4 is not one of 3, 5"):
        toonkit.Style(style)
    with pytest.raises(ValueError, match="default 4 is not one of its choices"):
        toonkit.register_edge(fresh("bad_choice"), reads=["Z"], fn=print, params={"n": {"default": 4, "choices": [3]}})


@pytest.mark.parametrize("size, source, magnitude, threshold", [
    (3, "Nv", "l1", 0.25), (5, "Nv", "l1", 0.4), (3, "N", "l2", 0.3), (5, "Z", "l2", 0.1), (3, "Z", "l1", 0.05)])
def test14_the_numpy_sobel_as_a_plugin_agrees_with_the_cpp_one(teapot, size, source, magnitude, threshold):
    """python/bench/measure_overhead.py times this twin against the C++ plugin:
    the figure counts only if both compute the same mask."""
    name = fresh("sobel_py")
    toonkit.register_edge(name, reads=sobel_reads, fn=sobel_plugin_fn, params=SOBEL_PARAMS)
    params = dict(size=size, source=source, magnitude=magnitude, threshold=threshold)
    frame = toonkit.render(teapot, toonkit.Style({"shader": {"plugin": "flat"},
                                                  "edges": [dict(plugin="sobel", thin=False, **params),
                                                            dict(plugin=name, **params)]}),
                           width=W, height=H, ssaa=2)
    cpp, py = frame.aov("edges.0_sobel"), frame.aov(f"edges.1_{name}")
    assert np.count_nonzero(cpp) > 50
    assert np.array_equal(py, cpp)
