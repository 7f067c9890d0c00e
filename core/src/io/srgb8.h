// srgb8.h (internal): linear values to 8-bit sRGB codes, by table.
//
// Writing a PNG quantizes three channels per pixel with
// lround(linear_to_srgb(v) * 255): a powf each, a visible part of a small
// frame's whole run. The code is a step function of v with 255 steps, so
// it is found here from the steps' thresholds instead, with the same result
// for every float (Srgb8.test01_table_matches_the_formula tests it over every float
// in [0, 1] at a stride, and next to every threshold).
#pragma once

#include "toonkit/math.h"

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace toonkit {

// The code the formula gives: what the table must reproduce.
inline uint8_t srgb8_by_formula(float v) { return uint8_t(std::lround(linear_to_srgb(v) * 255.0)); }

class Srgb8Table {
public:
    static const Srgb8Table& get() {
        static const Srgb8Table table;
        return table;
    }

    uint8_t operator()(float v) const {
        if (!(v > 0.0f)) return 0;  // also NaN, as linear_to_srgb
        if (v >= 1.0f) return 255;
        uint32_t bits;
        std::memcpy(&bits, &v, sizeof bits);
        int code = m_first_code[bits >> kBucketShift];
        while (code < 255 && v >= m_threshold[size_t(code)]) ++code;
        return uint8_t(code);
    }

private:
    // A bucket is 2^15 consecutive floats (1/256 of a binade): the code
    // rises by at most one or two within one, so the loop above is short.
    static constexpr int kBucketShift = 15;
    static constexpr uint32_t kOneBits = 0x3f800000u;  // 1.0f

    static float from_bits(uint32_t bits) {
        float v;
        std::memcpy(&v, &bits, sizeof v);
        return v;
    }

    Srgb8Table() {
        // m_threshold[k]: the smallest float with a code above k (the formula
        // is monotonic in v, and positive floats are ordered as their bits).
        for (int k = 0; k < 255; ++k) {
            uint32_t lo = 0, hi = kOneBits;  // code(lo) <= k < code(hi)
            while (hi - lo > 1) {
                const uint32_t mid = lo + (hi - lo) / 2;
                (srgb8_by_formula(from_bits(mid)) > k ? hi : lo) = mid;
            }
            m_threshold[size_t(k)] = from_bits(hi);
        }
        int code = 0;
        for (uint32_t b = 0; b < m_first_code.size(); ++b) {
            const float first = from_bits(b << kBucketShift);
            while (code < 255 && first >= m_threshold[size_t(code)]) ++code;
            m_first_code[b] = uint8_t(code);
        }
    }

    std::array<float, 255> m_threshold{};
    std::array<uint8_t, (kOneBits >> kBucketShift)> m_first_code{};
};

}  // namespace toonkit
