// bench_pipeline: whole frames through the pipeline, scene already loaded,
// as per-stage medians over several runs; several styles on one scene run
// interleaved, so their ratio is measured under the same load. This is the
// figure of issue 3 (what the pass graph's skips save: a depth-only style
// against the full one, on the teapot and on the dragon) and the in-process
// side of issue 8's grid.
//
//   bench_pipeline [--scene teapot|PATH]... [--style NAME=default|PATH]... [--size WxH]
//                  [--ssaa N] [--runs N] [--threads N] [--json OUT]
#include "bench_util.h"

#include "toonkit/loaders.h"
#include "toonkit/pipeline.h"
#include "toonkit/registry.h"
#include "toonkit/style.h"

#include <cstdio>
#include <map>
#include <sstream>

using namespace toonkit;
using namespace toonkit::bench;

namespace {

struct NamedStyle {
    std::string name;
    Style style;
};

}  // namespace

int main(int argc, char** argv) {
    Args args(argc, argv,
              "bench_pipeline [--scene teapot|PATH]... [--style NAME=default|PATH]... [--size WxH] "
              "[--ssaa N] [--runs N] [--threads N] [--json OUT]");
    std::vector<std::string> scenes = args.values("--scene");
    std::vector<std::string> style_specs = args.values("--style");
    const std::string size = args.value("--size", "1920x1080");
    const int ssaa = args.integer("--ssaa", 1);
    const int runs = args.integer("--runs", 7);
    const int threads = args.integer("--threads", 0);
    const std::string out_path = args.value("--json", "");
    args.finish();
    if (scenes.empty()) scenes.push_back("teapot");
    if (style_specs.empty()) style_specs.push_back("default=default");
    int width = 0, height = 0;
    {
        char x = 0;
        std::istringstream in(size);
        if (!(in >> width >> x >> height) || x != 'x') args.fail("--size: '" + size + "' is not WxH");
    }

    Json result;
    result["benchmark"] = "pipeline";
    result["load_1min_at_start"] = load_average_1min();
    result["width"] = width;
    result["height"] = height;
    result["ssaa"] = ssaa;
    Json rows = Json::array();
    try {
        Registry& registry = Registry::global();
        std::vector<NamedStyle> styles;
        for (const auto& spec : style_specs) {
            const auto eq = spec.find('=');
            if (eq == std::string::npos) args.fail("--style: '" + spec + "' is not NAME=default|PATH");
            const std::string name = spec.substr(0, eq), path = spec.substr(eq + 1);
            styles.push_back({name, path == "default" ? Style::default_style(registry) : Style::load(path, registry)});
        }
        RenderOptions options;
        options.width = width;
        options.height = height;
        options.ssaa = ssaa;
        options.threads = threads;

        for (const auto& spec : scenes) {
            const Scene scene = spec == "teapot" ? make_teapot_scene() : load_scene(spec);
            for (const auto& s : styles) render(scene, s.style, options, registry);  // warm-up
            // stage -> samples, per style; runs interleaved across the styles
            std::vector<std::map<std::string, std::vector<double>>> stage_samples(styles.size());
            std::vector<std::vector<double>> totals(styles.size());
            std::vector<Stats> last(styles.size());
            for (int r = 0; r < runs; ++r)
                for (size_t k = 0; k < styles.size(); ++k) {
                    // rotate the order so no style always follows the same one
                    const size_t i = (k + size_t(r)) % styles.size();
                    const auto t0 = Clock::now();
                    Frame frame = render(scene, styles[i].style, options, registry);
                    totals[i].push_back(ms_since(t0));
                    for (const auto& [stage, ms] : frame.stats.stage_ms) stage_samples[i][stage].push_back(ms);
                    last[i] = frame.stats;
                }
            for (size_t i = 0; i < styles.size(); ++i) {
                Json row;
                row["scene"] = spec;
                row["triangles"] = scene.triangle_count();
                row["style"] = styles[i].name;
                row["total"] = summary(totals[i]);
                Json stages;
                double stage_sum = 0.0;
                for (const auto& [stage, ms] : last[i].stage_ms) {
                    stages[stage] = summary(stage_samples[i][stage]);
                    stage_sum += median(stage_samples[i][stage]);
                }
                row["stages"] = stages;
                row["stage_medians_sum_ms"] = stage_sum;
                Json counters;
                for (const auto& [name, value] : last[i].counters) counters[name] = value;
                row["counters"] = counters;
                Json skips = Json::array();
                for (const auto& [what, why] : last[i].skips) skips.push_back(what + ": " + why);
                row["skips"] = skips;
                row["ratio_to_first_style"] = median(totals[i]) / median(totals[0]);
                rows.push_back(row);
                std::fprintf(stderr, "%-36s %-14s frame %8.2f ms (median of %d; %.3fx of '%s')\n", spec.c_str(),
                             styles[i].name.c_str(), median(totals[i]), runs, median(totals[i]) / median(totals[0]),
                             styles[0].name.c_str());
            }
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_pipeline: %s\n", e.what());
        return 1;
    }
    result["rows"] = rows;
    result["peak_rss_bytes"] = peak_rss_bytes();
    result["load_1min_at_end"] = load_average_1min();
    emit(result, out_path);
    return 0;
}
