// libFuzzer target: parameter validation on its own, for each built-in
// plugin in turn: the first byte picks the plugin, the rest is the JSON
// object of its parameters.
#include "fuzz_common.h"

#include "plugin/param_validation.h"
#include "toonkit/registry.h"

#include <nlohmann/json.hpp>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (size < 1) return 0;
    static const std::vector<const toonkit::PluginHandle*> plugins = toonkit::Registry::global().list();
    if (plugins.empty()) return 0;
    const toonkit::PluginHandle* plugin = plugins[data[0] % plugins.size()];
    const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
    const nlohmann::json object = nlohmann::json::parse(text, nullptr, false);
    if (object.is_discarded()) return 0;  // the JSON parser is fuzzed by fuzz_style
    fuzz::expect_clean([&] {
        std::vector<std::string> problems;
        toonkit::Params p = toonkit::validate_params(plugin->info().params, object, "fuzz.json: edges[0]", problems);
        if (problems.empty()) {
            plugin->reads(p);
            plugin->create(p);
        }
    });
    return 0;
}
