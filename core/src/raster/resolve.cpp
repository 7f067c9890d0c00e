// resolve.cpp: supersampled G-buffer down to the output size (rules in
// toonkit/raster.h). Each channel is filtered by what it means: coverage is
// averaged, depth keeps the nearest surface, directions are averaged and
// renormalized, ids take a vote, since the mean of two ids is neither.
#include "toonkit/raster.h"

#include "toonkit/error.h"

#include "composite/box_filter.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace toonkit {

namespace {

enum class Rule { Coverage, Depth, Weighted, Id, Mean, Motion };

Rule rule_of(const std::string& channel) {
    if (channel == "A") return Rule::Coverage;
    if (channel == "Z") return Rule::Depth;
    if (channel.rfind("id.", 0) == 0) return Rule::Id;
    if (channel.rfind("albedo.", 0) == 0 || channel.rfind("uv.", 0) == 0 || channel == "NdotL") return Rule::Weighted;
    if (channel.rfind("motion.", 0) == 0) return Rule::Motion;
    return Rule::Mean;  // anything else a caller added: a plain box filter
}

}  // namespace

GBuffer resolve_gbuffer(const GBuffer& big, int factor) {
    if (factor < 1) throw Error(located("", "resolve_gbuffer", "factor must be at least 1, got " + std::to_string(factor)));
    if (big.width() % factor != 0 || big.height() % factor != 0)
        throw Error(located("", "resolve_gbuffer", "G-buffer size " + std::to_string(big.width()) + "x" +
                                                       std::to_string(big.height()) + " is not a multiple of " +
                                                       std::to_string(factor)));
    if (!big.has("A")) throw Error(located("", "resolve_gbuffer", "the G-buffer has no coverage channel A"));
    const int w = big.width() / factor, h = big.height() / factor;
    GBuffer out(w, h);
    for (const auto& [name, plane] : big.planes()) out.planes().emplace(name, Plane(w, h, GBuffer::background_value(name)));

    const Plane& coverage = big.plane("A");
    const Plane* depth = big.has("Z") ? &big.plane("Z") : nullptr;
    const float inf = std::numeric_limits<float>::infinity();
    const int samples = factor * factor;

    // Directions are resolved as triples, everything else channel by channel.
    std::vector<std::pair<const Plane*, Plane*>> scalar[6];
    std::vector<std::array<std::pair<const Plane*, Plane*>, 3>> directions;
    for (const char* group : {"N", "Nv"}) {
        if (!big.has_group(group)) continue;
        std::array<std::pair<const Plane*, Plane*>, 3> triple;
        const std::vector<std::string>& names = channels_of(group);
        for (int k = 0; k < 3; ++k) triple[size_t(k)] = {&big.plane(names[size_t(k)]), &out.plane(names[size_t(k)])};
        directions.push_back(triple);
    }
    for (const auto& [name, plane] : big.planes()) {
        if (name.rfind("N.", 0) == 0 || name.rfind("Nv.", 0) == 0) {
            if (big.has_group(name.substr(0, name.find('.')))) continue;
        }
        scalar[int(rule_of(name))].push_back({&plane, &out.plane(name)});
    }

    tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& rows) {
        std::vector<int> covered(static_cast<size_t>(samples));  // sample indices, reused per pixel
        std::vector<float> votes(static_cast<size_t>(samples));
        auto sample_at = [&](const Plane& p, int x, int y, int s) {
            return p.at(x * factor + s % factor, y * factor + s / factor);
        };
        for (int y = rows.begin(); y != rows.end(); ++y) {
            for (int x = 0; x < w; ++x) {
                double a_sum = 0;
                int n_covered = 0;
                for (int s = 0; s < samples; ++s) {
                    const float a = sample_at(coverage, x, y, s);
                    a_sum += a;
                    if (a > 0.0f) covered[size_t(n_covered++)] = s;
                }
                for (auto [src, dst] : scalar[int(Rule::Coverage)]) dst->at(x, y) = float(a_sum / samples);
                for (auto [source, dst] : scalar[int(Rule::Mean)]) {
                    const Plane* src = source;  // (clang 14 lambdas cannot capture a structured binding)
                    const double sum =
                        box_sum<double>(x, y, factor, [&](int sx, int sy) { return double(src->at(sx, sy)); });
                    dst->at(x, y) = float(sum / samples);
                }
                if (n_covered == 0) continue;  // every other channel keeps its background
                for (auto [src, dst] : scalar[int(Rule::Depth)]) {
                    float z = inf;
                    for (int i = 0; i < n_covered; ++i) z = std::min(z, sample_at(*src, x, y, covered[size_t(i)]));
                    dst->at(x, y) = z;
                }
                auto weighted_mean = [&](const Plane& src) {
                    double sum = 0;
                    for (int i = 0; i < n_covered; ++i) {
                        const int s = covered[size_t(i)];
                        sum += double(sample_at(coverage, x, y, s)) * sample_at(src, x, y, s);
                    }
                    return sum / a_sum;
                };
                for (auto [src, dst] : scalar[int(Rule::Weighted)]) dst->at(x, y) = float(weighted_mean(*src));
                // Motion is in pixels: weighted like albedo, then in output pixels.
                for (auto [src, dst] : scalar[int(Rule::Motion)])
                    dst->at(x, y) = float(weighted_mean(*src) / factor);
                for (auto [src, dst] : scalar[int(Rule::Id)]) {
                    for (int i = 0; i < n_covered; ++i) votes[size_t(i)] = sample_at(*src, x, y, covered[size_t(i)]);
                    std::sort(votes.begin(), votes.begin() + n_covered);
                    // Longest run in sorted order; the first longest is the smallest id.
                    float best = votes[0];
                    int best_run = 0;
                    for (int i = 0; i < n_covered;) {
                        int j = i;
                        while (j < n_covered && votes[size_t(j)] == votes[size_t(i)]) ++j;
                        if (j - i > best_run) {
                            best_run = j - i;
                            best = votes[size_t(i)];
                        }
                        i = j;
                    }
                    dst->at(x, y) = best;
                }
                for (const auto& triple : directions) {
                    double sum[3] = {0, 0, 0};
                    for (int i = 0; i < n_covered; ++i) {
                        const int s = covered[size_t(i)];
                        const double a = sample_at(coverage, x, y, s);
                        for (int k = 0; k < 3; ++k) sum[k] += a * sample_at(*triple[size_t(k)].first, x, y, s);
                    }
                    double len = std::sqrt(sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]);
                    if (!(len > 1e-12)) {
                        // Opposite normals cancelled: keep the nearest covered sample's.
                        int nearest = covered[0];
                        if (depth) {
                            for (int i = 1; i < n_covered; ++i) {
                                const int s = covered[size_t(i)];
                                if (sample_at(*depth, x, y, s) < sample_at(*depth, x, y, nearest)) nearest = s;
                            }
                        }
                        for (int k = 0; k < 3; ++k) sum[k] = sample_at(*triple[size_t(k)].first, x, y, nearest);
                        len = std::sqrt(sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]);
                    }
                    for (int k = 0; k < 3; ++k) triple[size_t(k)].second->at(x, y) = len > 0 ? float(sum[k] / len) : 0.0f;
                }
            }
        }
    });
    return out;
}

}  // namespace toonkit
