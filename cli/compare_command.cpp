// `toonkit compare A B --mode fill|lines|normals|depth|motion`, and
// `toonkit compare SEQ [REF_SEQ] --mode temporal --aovs AOV_SEQ --frames A-B`.
#include "commands.h"

#include "toonkit/compare.h"
#include "toonkit/error.h"
#include "toonkit/registry.h"
#include "toonkit/sequence.h"
#include "toonkit/style.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>

namespace toonkit::cli {

namespace {

// The toon ramp of a style file, for band flicker.
RampSteps ramp_of_style(const std::string& path) {
    const Style style = Style::load(path, Registry::global());
    if (style.shader.plugin != "toon")
        throw Error(located(path, "shader.plugin", "is '" + style.shader.plugin +
                                                       "': band flicker needs the toon shader's ramp"));
    return style.shader.params.get_ramp("ramp");
}

nlohmann::ordered_json pair_json(const TemporalPair& p, TemporalMeasure measure) {
    nlohmann::ordered_json j;
    j["frame"] = p.frame;
    if (measure == TemporalMeasure::Lines) {
        j["line_flicker"] = p.line_flicker;
        j["vanished"] = p.vanished;
        j["appeared"] = p.appeared;
        j["lines"] = p.lines;
        j["lines_next"] = p.lines_next;
    } else {
        j["band_flicker"] = p.band_flicker;
        j["band_points"] = p.band_points;
    }
    return j;
}

int run_temporal(const CompareArgs& args) {
    if (args.aovs.empty()) throw Error("--mode temporal: needs --aovs, the frames' AOVs with motion vectors");
    if (args.frames.empty()) throw Error("--mode temporal: needs --frames, e.g. --frames 1-48");
    TemporalOptions options;
    options.measure = args.bands.empty() ? TemporalMeasure::Lines : TemporalMeasure::Bands;
    options.tolerance_px = args.tolerance_given ? args.tolerance : 1.0;
    if (!args.bands.empty()) options.ramp = ramp_of_style(args.bands);
    const std::vector<int> frames = parse_frame_range(args.frames, "--frames").frames();
    std::vector<std::string> labels{args.a};
    std::vector<TemporalResult> results{temporal_coherence(args.a, args.aovs, frames, options)};
    if (!args.b.empty()) {
        labels.push_back(args.b);
        results.push_back(temporal_coherence(
            args.b, args.reference_aovs.empty() ? args.aovs : args.reference_aovs, frames, options));
    }
    if (!args.report.empty()) write_temporal_report(args.report, labels, results, options);
    if (args.json) {
        nlohmann::ordered_json j;
        j["mode"] = "temporal";
        j["measure"] = options.measure == TemporalMeasure::Lines ? "lines" : "bands";
        j["frames"] = args.frames;
        for (size_t s = 0; s < results.size(); ++s) {
            nlohmann::ordered_json side;
            side["images"] = labels[s];
            for (const auto& [k, v] : results[s].summary) side["summary"][k] = v;
            side["pairs"] = nlohmann::ordered_json::array();
            for (const TemporalPair& p : results[s].pairs) side["pairs"].push_back(pair_json(p, options.measure));
            j[s == 0 ? "ours" : "reference"] = side;
        }
        std::cout << j.dump(2) << "\n";
        return 0;
    }
    std::cout << "temporal " << (options.measure == TemporalMeasure::Lines ? "lines" : "bands") << ", frames "
              << args.frames << "\n";
    for (size_t s = 0; s < results.size(); ++s) {
        std::cout << (s == 0 ? "ours: " : "reference: ") << labels[s] << "\n";
        for (const auto& [k, v] : results[s].summary) std::printf("  %-26s %.6g\n", k.c_str(), v);
    }
    return 0;
}

}  // namespace

int run_compare(const CompareArgs& args) {
    if (args.mode == "temporal") return run_temporal(args);
    if (args.b.empty()) throw Error("compare: needs the reference image B (only --mode temporal takes one sequence)");
    for (const auto& [flag, value] : {std::pair{"--aovs", args.aovs}, {"--reference-aovs", args.reference_aovs},
                                      {"--frames", args.frames}, {"--bands", args.bands}})
        if (!value.empty()) throw Error(std::string(flag) + ": only for --mode temporal");
    if (args.mode != "lines")
        for (const auto& [flag, given] : {std::pair{"--twin", !args.twin.empty()},
                                          {"--reference-twin", !args.reference_twin.empty()},
                                          {"--line-color", !args.line_color.empty()}})
            if (given) throw Error(std::string(flag) + ": only for --mode lines");
    CompareOptions options;
    options.mode = parse_compare_mode(args.mode);
    options.line_tolerance_px = args.tolerance;
    options.our_twin = args.twin;
    options.reference_twin = args.reference_twin;
    if (!args.line_color.empty()) {
        for (const float c : args.line_color)
            if (!(c >= 0.0f && c <= 1.0f)) throw Error("--line-color: each of R,G,B must be in [0, 1] (linear)");
        if (args.twin.empty() && args.reference_twin.empty())
            throw Error("--line-color: the lines' colour is read only against a twin (--twin, --reference-twin)");
        options.line_color = Vec3(args.line_color[0], args.line_color[1], args.line_color[2]);
    }
    Metrics metrics = compare_files(args.a, args.b, options);
    if (!args.report.empty()) write_compare_report(args.report, args.a, args.b, options, metrics);
    if (args.json) {
        nlohmann::ordered_json j;
        j["mode"] = args.mode;
        j["a"] = args.a;
        j["b"] = args.b;
        if (!args.twin.empty()) j["twin"] = args.twin;
        if (!args.reference_twin.empty()) j["reference_twin"] = args.reference_twin;
        for (const auto& [k, v] : metrics) j["metrics"][k] = v;
        std::cout << j.dump(2) << "\n";
    } else {
        std::cout << args.mode << ": " << args.a << (args.twin.empty() ? "" : " (twin " + args.twin + ")")
                  << " against " << args.b << (args.reference_twin.empty() ? "" : " (twin " + args.reference_twin + ")")
                  << "\n";
        for (const auto& [k, v] : metrics) std::printf("  %-22s %.6g\n", k.c_str(), v);
    }
    return 0;
}

}  // namespace toonkit::cli
