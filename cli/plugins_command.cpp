// `toonkit plugins`: every plugin found, its path, kind and parameter table.
#include "commands.h"

#include "toonkit/registry.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>

namespace toonkit::cli {

int run_plugins(const PluginsArgs& args) {
    Registry& registry = Registry::global();
    for (const auto& p : args.plugins) registry.load_path(p);
    auto plugins = registry.list();
    if (args.json) {
        nlohmann::ordered_json out = nlohmann::ordered_json::array();
        for (const PluginHandle* h : plugins) {
            const PluginInfo& info = h->info();
            nlohmann::ordered_json j;
            j["name"] = info.name;
            j["kind"] = to_string(info.kind);
            if (info.kind == PluginKind::Edge) j["output"] = info.output == EdgeOutput::Lines ? "lines" : "image";
            j["path"] = h->path();
            j["doc"] = info.doc;
            j["parameters"] = nlohmann::ordered_json::array();
            for (const auto& s : info.params) {
                nlohmann::ordered_json choices = s.choices;
                if (s.type == ParamType::IntChoice) choices = s.int_choices;
                j["parameters"].push_back({{"name", s.name},
                                           {"type", to_string(s.type)},
                                           {"default", s.required ? std::string("(required)") : format_value(s.default_value)},
                                           {"min", s.min},
                                           {"max", s.max},
                                           {"min_exclusive", s.min_exclusive},
                                           {"choices", choices},
                                           {"doc", s.doc}});
            }
            out.push_back(j);
        }
        std::cout << out.dump(2) << "\n";
    } else {
        for (const PluginHandle* h : plugins) {
            const PluginInfo& info = h->info();
            std::cout << info.name << " (" << to_string(info.kind);
            if (info.kind == PluginKind::Edge) std::cout << ", " << (info.output == EdgeOutput::Lines ? "lines" : "image");
            std::cout << ")  " << h->path() << "\n    " << info.doc << "\n";
            for (const auto& s : info.params) {
                std::string range;
                if (s.type == ParamType::Enum) {
                    for (size_t i = 0; i < s.choices.size(); ++i) range += (i ? "|" : "") + s.choices[i];
                } else if (s.type == ParamType::IntChoice) {
                    for (size_t i = 0; i < s.int_choices.size(); ++i)
                        range += (i ? "|" : "") + std::to_string(s.int_choices[i]);
                } else if (s.type != ParamType::Bool && s.type != ParamType::String && s.type != ParamType::Path) {
                    char buf[96];
                    std::snprintf(buf, sizeof buf, "%s%g, %g]%s", s.min_exclusive ? "(" : "[", s.min, s.max,
                                  s.allow_auto ? "|auto" : "");
                    range = buf;
                }
                std::printf("    %-22s %-10s %-18s %-16s %s\n", s.name.c_str(), to_string(s.type),
                            s.required ? "(required)" : format_value(s.default_value).c_str(), range.c_str(),
                            s.doc.c_str());
            }
        }
    }
    for (const auto& e : registry.scan_errors()) std::cerr << "toonkit: warning: " << e << "\n";
    return 0;
}

}  // namespace toonkit::cli
