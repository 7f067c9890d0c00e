// `toonkit compare A B --mode fill|lines|normals|depth`.
#include "commands.h"

#include "toonkit/compare.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>

namespace toonkit::cli {

int run_compare(const CompareArgs& args) {
    CompareOptions options;
    options.mode = parse_compare_mode(args.mode);
    options.line_tolerance_px = args.tolerance;
    Metrics metrics = compare_files(args.a, args.b, options);
    if (!args.report.empty()) write_compare_report(args.report, args.a, args.b, options, metrics);
    if (args.json) {
        nlohmann::ordered_json j;
        j["mode"] = args.mode;
        j["a"] = args.a;
        j["b"] = args.b;
        for (const auto& [k, v] : metrics) j["metrics"][k] = v;
        std::cout << j.dump(2) << "\n";
    } else {
        std::cout << args.mode << ": " << args.a << " against " << args.b << "\n";
        for (const auto& [k, v] : metrics) std::printf("  %-22s %.6g\n", k.c_str(), v);
    }
    return 0;
}

}  // namespace toonkit::cli
