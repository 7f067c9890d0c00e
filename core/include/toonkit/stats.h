// toonkit/stats.h: what a render did, for `--stats`, `--explain` and
// frame.stats: the time of each stage, the counters, every skip with its
// reason, and the pass graph that ran.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace toonkit {

struct PassNode {
    std::string name;                 // "raster", "shader:toon", "edge[0]:sobel", "composite", ...
    std::vector<std::string> reads;   // channel groups or node outputs
    std::vector<std::string> writes;
    bool ran = true;
    std::string skipped_because;      // when !ran
};

struct Stats {
    std::vector<std::pair<std::string, double>> stage_ms;  // in pipeline order
    std::vector<std::pair<std::string, int64_t>> counters;
    // Values the render set from the frame ("edge[0]:sobel.threshold" of
    // "threshold": "auto").
    std::vector<std::pair<std::string, double>> values;
    std::vector<std::pair<std::string, std::string>> skips;  // (what, why)
    std::vector<PassNode> graph;

    void add_time(const std::string& stage, double ms);
    void add_counter(const std::string& name, int64_t value);
    void add_value(const std::string& name, double value);
    int64_t counter(const std::string& name) const;  // 0 when absent
    double value(const std::string& name) const;     // NaN when absent
    double time(const std::string& stage) const;     // 0 when absent
    // Indented by `indent` spaces a level; -1: on one line (a shot's frames,
    // one object a line).
    std::string to_json(int indent = 2) const;
    std::string format_table() const;    // --stats
    std::string format_graph() const;    // --explain
};

}  // namespace toonkit
