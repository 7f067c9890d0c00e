// libFuzzer target: parameter validation on its own. The first byte picks
// what the rest is validated against:
//   below 0xC0: a built-in plugin (the byte modulo their count); the rest is
//     the JSON object of its parameters, and a valid one is also handed to
//     the plugin's reads() and create();
//   0xC0 and up: a parameter table as Python declares one (toonkit.register_*:
//     any type, bounds absent (infinite) or at the edges of double and int64,
//     exclusive lower ends, required or defaulted); the next byte is the
//     parameter count (1 to 4), then three bytes a parameter (type, flags,
//     bounds), then the JSON object.
#include "fuzz_common.h"

#include "plugin/param_validation.h"
#include "toonkit/registry.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <limits>

namespace {

// Bounds a Python declaration can give: none (infinite), ordinary ones, and
// the values where a double stops converting to int64_t.
constexpr double kBounds[] = {-std::numeric_limits<double>::infinity(),
                              std::numeric_limits<double>::infinity(),
                              0.0,
                              1.0,
                              -1.0,
                              0.5,
                              9223372036854775807.0,   // 2^63, past int64_t
                              -9223372036854775808.0,  // -2^63, its least
                              1e300,
                              -1e300,
                              std::numeric_limits<double>::denorm_min(),
                              4.0};

// A table from the bytes, built as the Python binding builds one (param_spec
// in python/src/plugin_bindings.cpp): a default when not required, inside
// the range (Python refuses one outside).
std::vector<toonkit::ParamSpec> python_table(const uint8_t*& data, size_t& size) {
    std::vector<toonkit::ParamSpec> table;
    if (size < 1) return table;
    const int count = 1 + data[0] % 4;
    ++data, --size;
    const std::vector<toonkit::ParamType>& types = toonkit::param_types();
    for (int k = 0; k < count && size >= 3; ++k, data += 3, size -= 3) {
        toonkit::ParamSpec s;
        s.name = {'p', char('0' + k)};
        s.type = types[data[0] % types.size()];
        const uint8_t flags = data[1], bounds = data[2];
        const double a = kBounds[(bounds & 15) % std::size(kBounds)], b = kBounds[(bounds >> 4) % std::size(kBounds)];
        if (flags & 1) s.min = std::min(a, b);
        if (flags & 2) s.max = std::max(a, b);
        s.min_exclusive = (flags & 4) != 0;
        s.required = (flags & 8) != 0;
        if (s.type == toonkit::ParamType::Enum) s.choices = {"a", "b"};
        if (s.type == toonkit::ParamType::IntChoice) s.int_choices = {3, 5};
        if (!s.required) {
            // A value inside [min, max] (or the range's only value), of the type.
            const double lo = std::isfinite(s.min) ? s.min : -2.0, hi = std::isfinite(s.max) ? s.max : 2.0;
            const double mid = std::isfinite(lo + hi) ? lo + (hi - lo) / 2 : 0.0;
            switch (s.type) {
                case toonkit::ParamType::Bool: s.default_value = bool(flags & 16); break;
                case toonkit::ParamType::Int: s.default_value = int64_t(std::clamp(mid, -1e18, 1e18)); break;
                case toonkit::ParamType::Float: s.default_value = mid; break;
                case toonkit::ParamType::String:
                case toonkit::ParamType::Path: s.default_value = std::string(); break;
                case toonkit::ParamType::Enum: s.default_value = std::string("a"); break;
                case toonkit::ParamType::Color: s.default_value = std::vector<double>{mid, mid, mid}; break;
                case toonkit::ParamType::FloatList: s.default_value = std::vector<double>{mid}; break;
                case toonkit::ParamType::Ramp: s.default_value = toonkit::RampSteps{{mid, mid}}; break;
                case toonkit::ParamType::IntChoice: s.default_value = int64_t(3); break;
            }
        }
        table.push_back(std::move(s));
    }
    return table;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (size < 1) return 0;
    static const std::vector<const toonkit::PluginHandle*> plugins = toonkit::Registry::global().list();
    const uint8_t selector = data[0];
    ++data, --size;
    const toonkit::PluginHandle* plugin = nullptr;
    std::vector<toonkit::ParamSpec> table;
    if (selector < 0xC0) {
        if (plugins.empty()) return 0;
        plugin = plugins[selector % plugins.size()];
    } else {
        table = python_table(data, size);
        if (table.empty()) return 0;
    }
    const std::string text(reinterpret_cast<const char*>(data), size);
    const nlohmann::json object = nlohmann::json::parse(text, nullptr, false);
    if (object.is_discarded()) return 0;  // the JSON parser is fuzzed by fuzz_style
    fuzz::expect_clean([&] {
        std::vector<std::string> problems;
        toonkit::Params p = toonkit::validate_params(plugin ? plugin->info().params : table, object,
                                                     "fuzz.json: edges[0]", problems);
        if (problems.empty() && plugin) {
            plugin->reads(p);
            plugin->create(p);
        }
    });
    return 0;
}
