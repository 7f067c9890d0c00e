// `toonkit render`.
#include "commands.h"

#include "toonkit/error.h"
#include "toonkit/image_io.h"
#include "toonkit/loaders.h"
#include "toonkit/pipeline.h"
#include "toonkit/registry.h"
#include "toonkit/svg.h"

#include <tbb/global_control.h>

#include <chrono>
#include <iostream>
#include <optional>

namespace toonkit::cli {

int run_render(const RenderArgs& args) {
    using Clock = std::chrono::steady_clock;
    Registry& registry = Registry::global();
    for (const auto& p : args.plugins) registry.load_path(p);

    // Refuse before any work: an output must never replace an input.
    std::vector<std::string> inputs;
    if (!args.scene.empty()) inputs.push_back(args.scene);
    if (!args.style.empty()) inputs.push_back(args.style);
    for (const auto& out : {args.output, args.aovs, args.svg})
        if (!out.empty()) refuse_overwriting_inputs(out, inputs);
    WriteOptions write_options;
    write_options.bits = args.png_bits;
    write_options.png_compression = args.png_compression;
    if (const std::string problem = write_options_problem(write_options, {"--png-bits", "--png-compression"});
        !problem.empty())
        throw Error(problem);

    // --threads bounds every stage of the command, the load and the write
    // included, not only render()'s.
    std::optional<tbb::global_control> thread_limit;
    if (args.threads > 0) thread_limit.emplace(tbb::global_control::max_allowed_parallelism, size_t(args.threads));

    auto t0 = Clock::now();
    Scene scene = args.scene.empty() ? make_teapot_scene() : load_scene(args.scene);
    const double load_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    for (const std::string& warning : scene.warnings) std::cerr << "toonkit: warning: " << warning << "\n";
    Style style = args.style.empty() ? Style::default_style(registry) : Style::load(args.style, registry);

    RenderOptions options;
    options.width = args.width;
    options.height = args.height;
    options.ssaa = args.ssaa;
    options.camera = args.camera;
    options.threads = args.threads;
    options.aovs = !args.aovs.empty();
    if (options.aovs)
        for (const auto& g : channel_groups()) options.extra_groups.insert(g);

    Frame frame = render(scene, style, options, registry);
    frame.stats.stage_ms.insert(frame.stats.stage_ms.begin(), {"load", load_ms});

    t0 = Clock::now();
    write_options.signed_values = frame.signed_fill;
    write_image(args.output, frame.image, write_options);
    if (!args.aovs.empty()) write_exr(args.aovs, aov_channels(frame));
    if (!args.svg.empty()) write_svg(args.svg, frame.lines, args.width, args.height, style.lines);
    frame.stats.add_time("write", std::chrono::duration<double, std::milli>(Clock::now() - t0).count());

    if (args.stats) std::cout << frame.stats.format_table();
    if (args.explain) std::cout << frame.stats.format_graph();
    if (args.stats_json) std::cout << frame.stats.to_json() << "\n";
    return 0;
}

}  // namespace toonkit::cli
