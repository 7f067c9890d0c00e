// bench_util.h: the timing harness the benchmarks share.
//
// Benchmarks print figures; they do not pass or fail. The machine they run on
// is shared and noisy, so every figure is the median of several runs (with the
// minimum and maximum beside it), and a ratio between two things is measured
// with their runs interleaved in one process, so that a burst of load from
// elsewhere hits both sides alike.
#pragma once

#include <nlohmann/json.hpp>

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace toonkit::bench {

using Json = nlohmann::ordered_json;
using Clock = std::chrono::steady_clock;

inline double ms_since(Clock::time_point start) {
    return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

inline double median(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Median, minimum, maximum and every sample, in milliseconds.
inline Json summary(const std::vector<double>& ms) {
    Json j;
    j["median_ms"] = median(ms);
    j["min_ms"] = ms.empty() ? 0.0 : *std::min_element(ms.begin(), ms.end());
    j["max_ms"] = ms.empty() ? 0.0 : *std::max_element(ms.begin(), ms.end());
    j["runs"] = ms.size();
    j["samples_ms"] = ms;
    return j;
}

// Times `fn` `runs` times after `warmup` untimed calls.
inline std::vector<double> time_runs(int runs, int warmup, const std::function<void()>& fn) {
    for (int i = 0; i < warmup; ++i) fn();
    std::vector<double> ms;
    for (int i = 0; i < runs; ++i) {
        const auto t0 = Clock::now();
        fn();
        ms.push_back(ms_since(t0));
    }
    return ms;
}

// Times `a` and `b` alternately (a, b, b, a, a, b, ...: the order flips every
// pair so that neither side always runs second, with warm caches).
inline void time_interleaved(int runs, int warmup, const std::function<void()>& a, const std::function<void()>& b,
                             std::vector<double>& a_ms, std::vector<double>& b_ms) {
    for (int i = 0; i < warmup; ++i) {
        a();
        b();
    }
    for (int i = 0; i < runs; ++i) {
        const bool a_first = i % 2 == 0;
        for (int k = 0; k < 2; ++k) {
            const bool run_a = (k == 0) == a_first;
            const auto t0 = Clock::now();
            (run_a ? a : b)();
            (run_a ? a_ms : b_ms).push_back(ms_since(t0));
        }
    }
}

// The process's peak resident set so far, in bytes.
inline long long peak_rss_bytes() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return static_cast<long long>(u.ru_maxrss) * 1024;  // Linux reports kilobytes
}

// The 1-minute load average, printed with every figure so a reader knows how
// busy the machine was.
inline double load_average_1min() {
    double load[1] = {0.0};
    return getloadavg(load, 1) == 1 ? load[0] : -1.0;
}

// A tiny argument reader: --name value pairs and bare flags, with a usage line
// on error. The benchmarks are run by bench/run, so this stays minimal.
class Args {
public:
    Args(int argc, char** argv, std::string usage) : m_usage(std::move(usage)) {
        for (int i = 1; i < argc; ++i) m_args.emplace_back(argv[i]);
    }
    bool flag(const std::string& name) {
        auto it = std::find(m_args.begin(), m_args.end(), name);
        if (it == m_args.end()) return false;
        m_args.erase(it);
        return true;
    }
    std::vector<std::string> values(const std::string& name) {
        std::vector<std::string> out;
        for (size_t i = 0; i < m_args.size();) {
            if (m_args[i] == name) {
                if (i + 1 >= m_args.size()) fail(name + " needs a value");
                out.push_back(m_args[i + 1]);
                m_args.erase(m_args.begin() + long(i), m_args.begin() + long(i) + 2);
            } else {
                ++i;
            }
        }
        return out;
    }
    std::string value(const std::string& name, const std::string& fallback) {
        auto v = values(name);
        return v.empty() ? fallback : v.back();
    }
    int integer(const std::string& name, int fallback) {
        const std::string v = value(name, std::to_string(fallback));
        try {
            size_t used = 0;
            const int n = std::stoi(v, &used);
            if (used == v.size()) return n;
        } catch (const std::exception&) {
        }
        fail(name + ": '" + v + "' is not an integer");
        return 0;
    }
    // A --size value WxH.
    void size(const std::string& text, int& w, int& h) const {
        char x = 0;
        std::istringstream in(text);
        if (!(in >> w >> x >> h) || x != 'x' || w <= 0 || h <= 0) fail("--size: '" + text + "' is not WxH");
    }
    // Call after reading every option: anything left over is a mistake.
    void finish() {
        if (!m_args.empty()) fail("unknown argument '" + m_args.front() + "'");
    }
    [[noreturn]] void fail(const std::string& message) const {
        std::fprintf(stderr, "%s\nusage: %s\n", message.c_str(), m_usage.c_str());
        std::exit(2);
    }

private:
    std::string m_usage;
    std::vector<std::string> m_args;
};

// Writes the result to `path` ("-" or empty: stdout).
inline void emit(const Json& result, const std::string& path) {
    const std::string text = result.dump(2) + "\n";
    if (path.empty() || path == "-") {
        std::fwrite(text.data(), 1, text.size(), stdout);
        return;
    }
    std::ofstream out(path);
    if (!out) throw std::runtime_error(path + ": cannot open for writing");
    out << text;
}

}  // namespace toonkit::bench
