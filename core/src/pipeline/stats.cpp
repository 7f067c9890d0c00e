// Render statistics: stage times, counters, skips, the pass graph.
#include "toonkit/stats.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <limits>
#include <sstream>

namespace toonkit {

void Stats::add_time(const std::string& stage, double ms) {
    for (auto& s : stage_ms)
        if (s.first == stage) { s.second += ms; return; }
    stage_ms.push_back({stage, ms});
}

void Stats::add_counter(const std::string& name, int64_t value) {
    for (auto& c : counters)
        if (c.first == name) { c.second += value; return; }
    counters.push_back({name, value});
}

void Stats::add_value(const std::string& name, double value) {
    for (auto& v : values)
        if (v.first == name) { v.second = value; return; }
    values.push_back({name, value});
}

double Stats::value(const std::string& name) const {
    for (const auto& v : values)
        if (v.first == name) return v.second;
    return std::numeric_limits<double>::quiet_NaN();
}

int64_t Stats::counter(const std::string& name) const {
    for (const auto& c : counters)
        if (c.first == name) return c.second;
    return 0;
}

double Stats::time(const std::string& stage) const {
    for (const auto& s : stage_ms)
        if (s.first == stage) return s.second;
    return 0.0;
}

std::string Stats::to_json(int indent) const {
    nlohmann::ordered_json j;
    j["stage_ms"] = nlohmann::ordered_json::object();
    for (const auto& s : stage_ms) j["stage_ms"][s.first] = s.second;
    j["counters"] = nlohmann::ordered_json::object();
    for (const auto& c : counters) j["counters"][c.first] = c.second;
    j["values"] = nlohmann::ordered_json::object();
    for (const auto& v : values) j["values"][v.first] = v.second;
    j["skips"] = nlohmann::ordered_json::array();
    for (const auto& s : skips) j["skips"].push_back({{"what", s.first}, {"why", s.second}});
    j["graph"] = nlohmann::ordered_json::array();
    for (const auto& n : graph)
        j["graph"].push_back({{"name", n.name}, {"reads", n.reads}, {"writes", n.writes}, {"ran", n.ran},
                              {"skipped_because", n.skipped_because}});
    return j.dump(indent);
}

std::string Stats::format_table() const {
    std::ostringstream out;
    char line[256];
    double total = 0.0;
    out << "stage            time (ms)\n";
    for (const auto& s : stage_ms) {
        std::snprintf(line, sizeof line, "  %-14s %9.2f\n", s.first.c_str(), s.second);
        out << line;
        total += s.second;
    }
    std::snprintf(line, sizeof line, "  %-14s %9.2f\n", "total", total);
    out << line;
    if (!counters.empty()) out << "counters\n";
    for (const auto& c : counters) out << "  " << c.first << " = " << c.second << "\n";
    if (!values.empty()) out << "values set from the frame\n";
    for (const auto& v : values) {
        std::snprintf(line, sizeof line, "  %s = %.6g\n", v.first.c_str(), v.second);
        out << line;
    }
    if (!skips.empty()) out << "skipped\n";
    for (const auto& s : skips) out << "  " << s.first << ": " << s.second << "\n";
    return out.str();
}

std::string Stats::format_graph() const {
    std::ostringstream out;
    out << "pass graph (pulled from the outputs; only reachable passes run)\n";
    for (const auto& n : graph) {
        out << "  " << (n.ran ? "[ran]     " : "[skipped] ") << n.name;
        if (!n.reads.empty()) {
            out << "  reads:";
            for (const auto& r : n.reads) out << " " << r;
        }
        if (!n.writes.empty()) {
            out << "  writes:";
            for (const auto& w : n.writes) out << " " << w;
        }
        if (!n.ran) out << "  (" << n.skipped_because << ")";
        out << "\n";
    }
    if (!skips.empty()) out << "skips inside passes\n";
    for (const auto& s : skips) out << "  " << s.first << ": " << s.second << "\n";
    return out.str();
}

}  // namespace toonkit
