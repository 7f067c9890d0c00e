// The style file and parameter validation: every message's exact text.
#include "plugin/param_validation.h"
#include "toonkit/error.h"
#include "toonkit/registry.h"
#include "toonkit/style.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <limits>

using namespace toonkit;

namespace {

// In-process plugins with known parameter tables, so these tests do not
// depend on the real plugins' tables.
class FakeHandle final : public PluginHandle {
public:
    explicit FakeHandle(PluginInfo info) : m_info(std::move(info)) {}
    const PluginInfo& info() const override { return m_info; }
    const std::string& path() const override { return m_path; }
    ChannelSet reads(const Params&) const override { return {"Z"}; }
    std::unique_ptr<PluginInstance> create(const Params&) const override { return nullptr; }

private:
    PluginInfo m_info;
    std::string m_path = "<test>";
};

Registry& test_registry() {
    static Registry* r = [] {
        auto* reg = new Registry(Registry::Discovery::LoadedOnly);
        PluginInfo shader;
        shader.name = "toon";
        shader.kind = PluginKind::Shader;
        shader.params = {param_ramp("ramp", {{0.0, 0.5}, {0.5, 1.0}}, "steps"),
                         param_bool("specular", false, "highlight on"),
                         param_float("specular.power", 40.0, 0.0, 1e6, "exponent"),
                         param_float("specular.threshold", 0.9, 0.0, 1.0, "cut"),
                         param_enum("interpolation", "constant", {"constant", "linear"}, "ramp lookup")};
        reg->add(std::make_shared<FakeHandle>(shader));
        PluginInfo edge;
        edge.name = "contour";
        edge.kind = PluginKind::Edge;
        edge.params = {param_float("kp", 0.2, 0.0, 1.0, "threshold", LowerBound::Exclusive),
                       param_enum("source", "Z", {"Z", "Nv", "albedo"}, "channel"),
                       param_int("size", 3, 3, 5, "kernel"), param_color("tint", Vec3(0.0f), "colour"),
                       param_path("mask", "", "an image file")};
        reg->add(std::make_shared<FakeHandle>(edge));
        PluginInfo bare;  // a shader without parameters
        bare.name = "flat";
        bare.kind = PluginKind::Shader;
        reg->add(std::make_shared<FakeHandle>(bare));
        return reg;
    }();
    return *r;
}

std::string error_of(const std::string& json) {
    try {
        Style::parse(json, "style.json", test_registry());
    } catch (const Error& e) {
        return e.what();
    }
    return "(no error)";
}

}  // namespace

TEST(Style, test01_defaults_and_nested_groups) {
    Style s = Style::parse(R"({"shader": {"plugin": "toon", "specular": {"power": 12}},
                               "edges": [{"plugin": "contour", "kp": 0.5}]})",
                           "style.json", test_registry());
    EXPECT_EQ(s.shader.plugin, "toon");
    EXPECT_TRUE(s.shader.params.get_bool("specular"));
    EXPECT_DOUBLE_EQ(s.shader.params.get_float("specular.power"), 12.0);
    EXPECT_DOUBLE_EQ(s.shader.params.get_float("specular.threshold"), 0.9);
    ASSERT_EQ(s.edges.size(), 1u);
    EXPECT_EQ(s.edges[0].path, "edges[0]");
    EXPECT_DOUBLE_EQ(s.edges[0].params.get_float("kp"), 0.5);
    EXPECT_EQ(s.edges[0].params.get_string("source"), "Z");
    EXPECT_EQ(s.line_sets.at(0).style.width, 1.0f);
    EXPECT_EQ(s.background, Vec4(1.0f));
    // Without the group the flag keeps its default.
    Style off = Style::parse(R"({"shader": {"plugin": "toon"}})", "style.json", test_registry());
    EXPECT_FALSE(off.shader.params.get_bool("specular"));
}

TEST(Style, test02_all_unknown_keys_at_once_with_did_you_mean) {
    EXPECT_EQ(error_of(R"({"edges": [{"plugin": "contour", "kpp": 0.1, "sourse": "Z", "zebra": 1}]})"),
              "style.json: edges[0]: unknown keys 'kpp' (did you mean 'kp'?), 'sourse' (did you mean 'source'?), "
              "'zebra'; known: 'kp', 'source', 'size', 'tint', 'mask'");
    EXPECT_EQ(error_of(R"({"shaders": {}})"),
              "style.json: top level: unknown key 'shaders' (did you mean 'shader'?); known: 'shader', 'edges', "
              "'lines', 'background'");
}

TEST(Style, test03_out_of_range_and_wrong_types_name_the_json_path) {
    EXPECT_EQ(error_of(R"({"edges": [{"plugin": "contour"}, {"plugin": "contour", "kp": 0}]})"),
              "style.json: edges[1].kp: 0 is out of range (0, 1]");
    EXPECT_EQ(error_of(R"({"edges": [{"plugin": "contour", "kp": "big"}]})"),
              "style.json: edges[0].kp: expected a number, got a string");
    EXPECT_EQ(error_of(R"({"edges": [{"plugin": "contour", "size": 4.5}]})"),
              "style.json: edges[0].size: expected an integer, got a number");
    EXPECT_EQ(error_of(R"({"edges": [{"plugin": "contour", "source": "Nz"}]})"),
              "style.json: edges[0].source: 'Nz' is not one of 'Z', 'Nv', 'albedo' (did you mean 'Nv'?)");
    EXPECT_EQ(error_of(R"({"edges": [{"plugin": "contour", "tint": [1, 0]}]})"),
              "style.json: edges[0].tint: expected [r, g, b], got an array of 2");
    EXPECT_EQ(error_of(R"({"shader": {"plugin": "toon", "specular": {"threshold": 2}}})"),
              "style.json: shader.specular.threshold: 2 is out of range [0, 1]");
}

TEST(Style, test04_ramp_steps_checked) {
    EXPECT_EQ(error_of(R"({"shader": {"plugin": "toon", "ramp": [[0.5, 1], [0.2, 0.5]]}})"),
              "style.json: shader.ramp[1][0]: step index 0.2 must be greater than the previous step's 0.5 "
              "(steps in increasing order)");
    EXPECT_EQ(error_of(R"({"shader": {"plugin": "toon", "ramp": [[0.5, 1], [0.5, 0.5]]}})"),
              "style.json: shader.ramp[1][0]: step index 0.5 must be greater than the previous step's 0.5 "
              "(steps in increasing order)");
    EXPECT_EQ(error_of(R"({"shader": {"plugin": "toon", "ramp": []}})"),
              "style.json: shader.ramp: expected a non-empty array of [index, shade] steps, got an empty array");
    EXPECT_EQ(error_of(R"({"shader": {"plugin": "toon", "ramp": [[1.5, 1]]}})"),
              "style.json: shader.ramp[0][0]: 1.5 is out of range [0, 1]");
}

TEST(Style, test05_several_problems_one_line_each) {
    EXPECT_EQ(error_of(R"({"edges": [{"plugin": "contour", "kp": 3}, {"plugin": "sobelx"}],
                           "lines": {"width": -1, "colour": [0, 0, 0]}})"),
              "style.json: edges[0].kp: 3 is out of range (0, 1]\n"
              "style.json: edges[1].plugin: unknown plugin 'sobelx'; known edge plugins: contour\n"
              "style.json: lines: unknown key 'colour' (did you mean 'color'?); known: 'color', 'width', "
              "'width_unit', 'antialias', 'simplify', 'name', 'select', 'alpha', 'caps', 'join', 'chain', "
              "'split_angle', 'split_length', 'min_length', 'dashes', 'sampling', 'modifiers'\n"
              "style.json: lines.width: expected a number in (0, 64] (pixels)");
}

TEST(Style, test06_kinds_and_plugin_key_checked) {
    EXPECT_EQ(error_of(R"({"shader": {"plugin": "contour"}})"),
              "style.json: shader.plugin: 'contour' is an edge plugin, expected a shader plugin");
    EXPECT_EQ(error_of(R"({"edges": [{"kp": 0.1}]})"),
              "style.json: edges[0].plugin: missing (the name of an edge plugin)");
}

TEST(Style, test07_broken_json_names_line_and_column) {
    const std::string msg = error_of("{\n  \"edges\": [\n    {\"plugin\": \"contour\",}\n  ]\n}");
    EXPECT_EQ(msg.rfind("style.json:3:", 0), 0u) << msg;
    EXPECT_NE(msg.find("invalid JSON"), std::string::npos) << msg;
}

TEST(Style, test08_a_number_beyond_a_double_is_an_error_not_a_crash) {
    // nlohmann throws out_of_range (not parse_error) for it: found by fuzz_style
    // (tests/stress/fuzz/regressions/fuzz_style/number_overflow.json).
    EXPECT_EQ(error_of("5e04731983"),
              "style.json:1:1: invalid JSON: number overflow parsing '5e04731983' (beyond the range of a double)");
    EXPECT_EQ(error_of("{\n  \"edges\": [{\"plugin\": \"contour\", \"kp\": 1e999}]\n}"),
              "style.json:2:41: invalid JSON: number overflow parsing '1e999' (beyond the range of a double)");
}

TEST(Style, test09_round_trip_through_json) {
    Style s = Style::parse(R"({"edges": [{"plugin": "contour", "kp": 0.25}], "lines": {"width": 2.5},
                               "background": [0, 0, 0]})",
                           "style.json", test_registry());
    Style again = Style::parse(s.to_json(), "again.json", test_registry());
    EXPECT_DOUBLE_EQ(again.edges[0].params.get_float("kp"), 0.25);
    EXPECT_EQ(again.line_sets.at(0).style.width, 2.5f);
    EXPECT_EQ(again.background, Vec4(0, 0, 0, 1));
}

TEST(Style, test10_missing_file) {
    try {
        Style::load("/no/such/style.json", test_registry());
        FAIL();
    } catch (const Error& e) {
        EXPECT_STREQ(e.what(), "/no/such/style.json: cannot open style file");
    }
}

TEST(Style, test11_relative_paths_resolve_against_the_style_files_folder) {
    namespace fs = std::filesystem;
    const fs::path folder = fs::temp_directory_path() / "toonkit_test_style_paths";
    fs::create_directories(folder / "textures");
    const fs::path file = folder / "look.json";
    {
        std::ofstream out(file);
        out << R"({"edges": [{"plugin": "contour", "mask": "textures/ramp.png"},
                            {"plugin": "contour", "mask": "/abs/ramp.png"},
                            {"plugin": "contour"}]})";
    }
    const Style s = Style::load(file.string(), test_registry());
    // Relative: joined to the style's folder, whatever the working directory.
    EXPECT_EQ(s.edges[0].params.get_string("mask"), (folder / "textures" / "ramp.png").string());
    EXPECT_EQ(s.edges[1].params.get_string("mask"), "/abs/ramp.png");
    EXPECT_EQ(s.edges[2].params.get_string("mask"), "") << "unset stays unset";
    // The round trip keeps pointing at the same file from anywhere.
    const Style again = Style::parse(s.to_json(), "again.json", test_registry(), "/elsewhere");
    EXPECT_EQ(again.edges[0].params.get_string("mask"), (folder / "textures" / "ramp.png").string());
    fs::remove_all(folder);
}

TEST(Style, test12_paths_in_a_parsed_style_resolve_against_the_working_directory) {
    const Style s = Style::parse(R"({"edges": [{"plugin": "contour", "mask": "a/../b.png"}]})", "<dict>",
                                 test_registry());
    EXPECT_EQ(s.edges[0].params.get_string("mask"), (std::filesystem::current_path() / "b.png").string());
    EXPECT_EQ(error_of(R"({"edges": [{"plugin": "contour", "mask": [1]}]})"),
              "style.json: edges[0].mask: expected a file name (a string), got an array");
}

TEST(Style, test13_an_unbounded_integer_parameter_refuses_numbers_past_int64) {
    // What a parameter table declared from Python gives: an integer with no
    // min or max (issue 22: 1e300 was converted to int64_t, undefined).
    ParamSpec count;
    count.name = "count";
    count.type = ParamType::Int;
    count.default_value = int64_t(1);
    for (const char* text : {"1e300", "-1e300", "9223372036854775808", "18446744073709551615"}) {
        std::vector<std::string> problems;
        const nlohmann::json object = nlohmann::json::parse(std::string("{\"count\": ") + text + "}");
        validate_params({count}, object, "edges[0]", problems);
        ASSERT_EQ(problems.size(), 1u) << text;
        EXPECT_NE(problems[0].find("edges[0].count: "), std::string::npos) << problems[0];
        EXPECT_NE(problems[0].find(" is beyond the integers toonkit holds (-2^63 to 2^63 - 1)"), std::string::npos)
            << problems[0];
    }
    std::vector<std::string> problems;
    const Params ok = validate_params({count}, nlohmann::json::parse("{\"count\": -9223372036854775808}"), "e", problems);
    EXPECT_TRUE(problems.empty());
    EXPECT_EQ(ok.get_int("count"), std::numeric_limits<int64_t>::min());
}

TEST(Style, test14_a_plugin_without_parameters_says_so) {
    // Issue 28: "unknown key 'specular'; known: " with an empty list.
    EXPECT_EQ(error_of(R"({"shader": {"plugin": "flat", "specular": true}})"),
              "style.json: shader: unknown key 'specular'; 'flat' takes no parameters");
}

TEST(Style, test15_an_unknown_plugin_lists_the_plugins_of_its_kind) {
    // Issue 28: the list for an unknown edge plugin named the shaders too.
    EXPECT_EQ(error_of(R"({"edges": [{"plugin": "contur"}]})"),
              "style.json: edges[0].plugin: unknown plugin 'contur' (did you mean 'contour'?); known edge plugins: "
              "contour");
    EXPECT_EQ(error_of(R"({"shader": {"plugin": "tonn"}})"),
              "style.json: shader.plugin: unknown plugin 'tonn' (did you mean 'toon'?); known shaders: flat, toon");
    // A plugin of the other kind is still found, and named as such.
    EXPECT_EQ(error_of(R"({"edges": [{"plugin": "toon"}]})"),
              "style.json: edges[0].plugin: 'toon' is a shader plugin, expected an edge plugin");
}

TEST(Style, test16_to_json_writes_groups_nested_as_a_style_file_has_them) {
    // Issue 28: to_json wrote "specular.power", a key no style file has.
    const Style on = Style::parse(R"({"shader": {"plugin": "toon", "specular": {"power": 12}}})", "style.json",
                                  test_registry());
    const nlohmann::json j = nlohmann::json::parse(on.to_json());
    EXPECT_EQ(j["shader"]["specular"], nlohmann::json({{"power", 12.0}, {"threshold", 0.9}}));
    EXPECT_FALSE(j["shader"].contains("specular.power"));
    EXPECT_EQ(j["shader"]["plugin"], "toon");
    const Style again = Style::parse(on.to_json(), "again.json", test_registry());
    EXPECT_TRUE(again.shader.params.get_bool("specular"));
    EXPECT_DOUBLE_EQ(again.shader.params.get_float("specular.power"), 12.0);
    EXPECT_EQ(again.to_json(), on.to_json());
    // A flag that is off is written alone.
    const Style off = Style::parse(R"({"shader": {"plugin": "toon"}, "lines": {"width": 1.5, "color": [0.1, 0, 0]}})",
                                   "style.json", test_registry());
    const nlohmann::json k = nlohmann::json::parse(off.to_json());
    EXPECT_EQ(k["shader"]["specular"], false);
    EXPECT_FALSE(k["shader"].contains("specular.threshold"));
    // Keys in the documented order; floats as written, not as float-to-double noise.
    EXPECT_EQ(off.to_json().find("\"shader\""), 4u);
    EXPECT_LT(off.to_json().find("\"edges\""), off.to_json().find("\"lines\""));
    EXPECT_NE(off.to_json().find("\"color\": [0.1, 0.0, 0.0]"), std::string::npos) << off.to_json();
    EXPECT_NE(off.to_json().find("\"ramp\": [[0.0, 0.5], [0.5, 1.0]]"), std::string::npos) << off.to_json();
}

// Line sets (docs/design.md, "Line sets").
TEST(Style, test20_line_sets_parse_and_round_trip) {
    const Style s = Style::parse(R"({"lines": [
        {"name": "visible", "select": {"edge_types": ["silhouette", "sobel"], "objects": ["Cube"]},
         "width": 2, "caps": "butt", "join": "miter", "split_angle": 60, "min_length": 3,
         "modifiers": [{"type": "thickness", "by": "along", "curve": [[0, 0.2], [0.5, 1], [1, 0.2]]},
                       {"type": "color", "by": "distance", "range": [5, 20], "colors": [[0, [0, 0, 0]], [1, [0.5, 0.5, 0.5]]]},
                       {"type": "color", "by": "material", "influence": 0.5}]},
        {"name": "hidden", "select": {"visibility": "hidden"}, "color": [0.5, 0.5, 0.5], "alpha": 0.5,
         "dashes": [4, 2], "simplify": 0.5},
        {"name": "some", "select": {"visibility": [1, 2], "materials": ["Red"]}, "width": 0.01, "width_unit": "height"}
    ]})",
                                 "style.json", test_registry());
    ASSERT_EQ(s.line_sets.size(), 3u);
    const LineSet& v = s.line_sets[0];
    EXPECT_EQ(v.name, "visible");
    EXPECT_EQ(v.select.edge_types, (std::vector<std::string>{"silhouette", "sobel"}));
    EXPECT_EQ(v.select.objects, std::vector<std::string>{"Cube"});
    EXPECT_EQ(v.style.cap, StrokeCap::Butt);
    EXPECT_EQ(v.style.join, StrokeJoin::Miter);
    ASSERT_EQ(v.style.modifiers.size(), 3u);
    EXPECT_EQ(v.style.modifiers[0].blend, StrokeModifier::Blend::Multiply);  // thickness default
    EXPECT_EQ(v.style.modifiers[1].blend, StrokeModifier::Blend::Replace);   // colour default
    EXPECT_EQ(v.style.modifiers[1].range_max, 20.0f);
    EXPECT_EQ(v.style.modifiers[2].input, StrokeModifier::Input::Material);
    EXPECT_FALSE(v.style.plain());
    EXPECT_EQ(s.line_sets[1].select.qi_min, 1);
    EXPECT_EQ(s.line_sets[1].select.qi_max, std::numeric_limits<int>::max());
    EXPECT_EQ(s.line_sets[1].style.dashes, (std::vector<float>{4.0f, 2.0f}));
    EXPECT_EQ(s.simplify, 0.5f);
    EXPECT_EQ(s.line_sets[2].select.qi_max, 2);

    const Style again = Style::parse(s.to_json(), "again.json", test_registry());
    EXPECT_EQ(again.to_json(), s.to_json());
    EXPECT_EQ(again.line_sets[0].style.modifiers[0].curve, s.line_sets[0].style.modifiers[0].curve);
    EXPECT_EQ(again.line_sets[2].style.unit, LineStyle::Unit::HeightFraction);

    // The object form is one set that selects every visible line, and is
    // written back as an object; an empty array draws no lines.
    const Style one = Style::parse(R"({"lines": {"width": 2}})", "style.json", test_registry());
    ASSERT_EQ(one.line_sets.size(), 1u);
    EXPECT_TRUE(one.line_sets[0].select.edge_types.empty());
    EXPECT_TRUE(one.line_sets[0].style.plain());
    EXPECT_NE(one.to_json().find("\"lines\": {"), std::string::npos);
    EXPECT_TRUE(Style::parse(R"({"lines": []})", "style.json", test_registry()).line_sets.empty());
}

TEST(Style, test21_line_set_errors_name_their_place) {
    EXPECT_EQ(error_of(R"({"lines": [{"name": "a"}, {"name": "a"}]})"),
              "style.json: lines[1].name: 'a' is also lines[0]'s name");
    EXPECT_EQ(error_of(R"({"lines": [{"caps": "rund", "select": {"visibility": "hiden", "edge_typs": []}}]})"),
              "style.json: lines[0].select: unknown key 'edge_typs' (did you mean 'edge_types'?); known: "
              "'edge_types', 'visibility', 'objects', 'materials'\n"
              "style.json: lines[0].select.visibility: expected 'visible', 'hidden', 'all' or [min, max] quantitative "
              "invisibility (integers, 0 <= min <= max <= 255)\n"
              "style.json: lines[0].caps: 'rund' is not one of 'butt', 'round', 'square' (did you mean 'round'?)");
    EXPECT_EQ(error_of(R"({"lines": {"dashes": [4], "modifiers": [{"type": "thickness", "by": "distance"},
                                     {"type": "colour", "by": "along", "curve": [[0, 1], [0, 2]]},
                                     {"type": "thickness", "by": "material"}]}})"),
              "style.json: lines.dashes: expected [dash, gap, ...]: an even number of lengths (pixels)\n"
              "style.json: lines.modifiers[0].range: missing ([min, max] of the input, mapped to the curve's 0 and 1)\n"
              "style.json: lines.modifiers[0].curve: missing ([[t, value], ...])\n"
              "style.json: lines.modifiers[1].type: 'colour' is not one of 'thickness', 'color', 'alpha', 'function' (did you "
              "mean 'color'?)\n"
              "style.json: lines.modifiers[1].curve[1][0]: 0 does not increase on the point before it\n"
              "style.json: lines.modifiers[2].by: 'material' gives a colour: use it with \"type\": \"color\"");
    EXPECT_EQ(error_of(R"({"lines": [{"simplify": 0.5}, {"simplify": 1}]})"),
              "style.json: lines[1].simplify: 1 differs from an earlier set's 0.5 (centre lines are "
              "traced once a frame, for every set)");
    // A number beyond a float's range is refused, not converted.
    EXPECT_EQ(error_of(R"({"lines": {"modifiers": [{"type": "alpha", "by": "distance", "range": [-1e300, 1],
                                                    "curve": [[0, 1]]}]}})"),
              "style.json: lines.modifiers[0].range: expected [min, max] with min < max");
    EXPECT_EQ(error_of(R"({"lines": 3})"),
              "style.json: lines: expected a line set (an object) or an array of line sets");
    EXPECT_EQ(error_of(R"({"lines": {"width": 0.5, "width_unit": "height"}})"),
              "style.json: lines.width: expected a number in (0, 0.1] (of the image height)");
}
