"""Styles from files, dicts and text: one parser, so the same checks and the
same messages as the command line."""

import json

import numpy as np
import pytest

import toonkit
from conftest import cli_error, write_json

STYLE = {
    "shader": {"plugin": "toon", "ramp": [[0.0, 0.3], [0.5, 1.0]]},
    "edges": [{"plugin": "sobel", "source": "Nv", "size": 5, "threshold": 0.4},
              {"plugin": "contour", "source": "Z", "kp": 0.2}],
    "lines": {"color": [0, 0, 0], "width": 1.5},
    "background": [1, 1, 1, 1],
}


def test01_default_style():
    style = toonkit.Style()
    assert style.source == "<default style>"
    assert style.shader["plugin"] == "toon"
    assert repr(style).startswith("<toonkit.Style from '<default style>': shader toon, edges [")


def test02_dict_and_file_give_the_same_style(tmp_path):
    path = write_json(tmp_path / "style.json", STYLE)
    from_file = toonkit.Style.load(path)
    from_dict = toonkit.Style(STYLE)
    from_text = toonkit.Style.parse(json.dumps(STYLE))
    assert from_file.to_json() == from_dict.to_json() == from_text.to_json()
    assert from_file.source == str(path) and from_dict.source == "<style dict>"
    assert repr(from_dict) == "<toonkit.Style from '<style dict>': shader toon, edges [sobel, contour]>"


def test03_properties_hold_every_parameter():
    style = toonkit.Style(STYLE)
    assert style.shader["ramp"] == [[0.0, 0.3], [0.5, 1.0]]
    assert style.shader["specular"] is False  # the default, filled in
    assert [e["plugin"] for e in style.edges] == ["sobel", "contour"]
    assert style.edges[0]["size"] == 5 and style.edges[1]["kp"] == pytest.approx(0.2)
    assert style.lines["width"] == pytest.approx(1.5)
    assert np.array_equal(style.background, (1.0, 1.0, 1.0, 1.0))
    again = toonkit.Style(style.to_dict())
    assert again.to_json() == style.to_json()


def test04_numpy_values_are_accepted():
    spec = dict(STYLE, shader={"plugin": "toon", "ramp": np.array([[0.0, 0.25], [0.5, 1.0]], np.float32)},
                background=np.ones(4, np.float32))
    assert toonkit.Style(spec).shader["ramp"] == [[0.0, 0.25], [0.5, 1.0]]


def test05_bad_values_coming_in():
    with pytest.raises(ValueError, match="JSON compliant"):
        toonkit.Style({"edges": [{"plugin": "contour", "kp": float("nan")}]})
    with pytest.raises(TypeError, match="expected a dict"):
        toonkit.Style("style.json")
    with pytest.raises(TypeError, match="not JSON serializable"):
        toonkit.Style({"edges": [{"plugin": "contour", "kp": object()}]})


@pytest.mark.parametrize("spec, fragment", [
    ({"edges": [{"plugin": "contour", "kp": 0}]}, "edges[0].kp"),
    ({"edges": [{"plugin": "contuor"}]}, "did you mean 'contour'"),
    ({"edges": [{"plugin": "sobel", "sizee": 3}]}, "did you mean 'size'"),
    ({"shader": {"plugin": "sobel"}}, "expected a shader plugin"),
    ({"lines": {"width": -1}}, "lines.width"),
    ({"backgrund": [1, 1, 1]}, "did you mean 'background'"),
])
def test06_messages_are_the_command_lines(cli, tmp_path, spec, fragment):
    path = write_json(tmp_path / "bad.json", spec)
    with pytest.raises(toonkit.Error) as from_file:
        toonkit.Style.load(path)
    with pytest.raises(toonkit.Error) as from_dict:
        toonkit.Style(spec, source=str(path))
    expected = cli_error(cli("render", "--style", path, "-o", tmp_path / "out.png", "--width", 8, "--height", 8))
    assert str(from_file.value) == str(from_dict.value) == expected
    assert expected.startswith(f"{path}: ") and fragment in expected


def test07_invalid_json_text_names_line_and_column():
    with pytest.raises(toonkit.Error, match=r"^<string>:2:\d+: invalid JSON"):
        toonkit.Style.parse('{"edges":\n  [}')
