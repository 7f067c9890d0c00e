// teapot.cpp: the Utah teapot, tessellated from Martin Newell's 32 bicubic
// Bezier patches (1975, public data), with analytic normals, welded into one
// mesh that is closed wherever the patches meet; and the default scene built
// around it.
#include "toonkit/loaders.h"

#include "scene/framing.h"

#include <array>
#include <cmath>
#include <unordered_map>

namespace toonkit {
namespace {

// Newell's patches: 16 one-based indices into kVertices, row-major 4x4.
constexpr uint16_t kPatches[32][16] = {
    {  1,   2,   3,   4,   5,   6,   7,   8,   9,  10,  11,  12,  13,  14,  15,  16},
    {  4,  17,  18,  19,   8,  20,  21,  22,  12,  23,  24,  25,  16,  26,  27,  28},
    { 19,  29,  30,  31,  22,  32,  33,  34,  25,  35,  36,  37,  28,  38,  39,  40},
    { 31,  41,  42,   1,  34,  43,  44,   5,  37,  45,  46,   9,  40,  47,  48,  13},
    { 13,  14,  15,  16,  49,  50,  51,  52,  53,  54,  55,  56,  57,  58,  59,  60},
    { 16,  26,  27,  28,  52,  61,  62,  63,  56,  64,  65,  66,  60,  67,  68,  69},
    { 28,  38,  39,  40,  63,  70,  71,  72,  66,  73,  74,  75,  69,  76,  77,  78},
    { 40,  47,  48,  13,  72,  79,  80,  49,  75,  81,  82,  53,  78,  83,  84,  57},
    { 57,  58,  59,  60,  85,  86,  87,  88,  89,  90,  91,  92,  93,  94,  95,  96},
    { 60,  67,  68,  69,  88,  97,  98,  99,  92, 100, 101, 102,  96, 103, 104, 105},
    { 69,  76,  77,  78,  99, 106, 107, 108, 102, 109, 110, 111, 105, 112, 113, 114},
    { 78,  83,  84,  57, 108, 115, 116,  85, 111, 117, 118,  89, 114, 119, 120,  93},
    {121, 122, 123, 124, 125, 126, 127, 128, 129, 130, 131, 132, 133, 134, 135, 136},
    {124, 137, 138, 121, 128, 139, 140, 125, 132, 141, 142, 129, 136, 143, 144, 133},
    {133, 134, 135, 136, 145, 146, 147, 148, 149, 150, 151, 152,  69, 153, 154, 155},
    {136, 143, 144, 133, 148, 156, 157, 145, 152, 158, 159, 149, 155, 160, 161,  69},
    {162, 163, 164, 165, 166, 167, 168, 169, 170, 171, 172, 173, 174, 175, 176, 177},
    {165, 178, 179, 162, 169, 180, 181, 166, 173, 182, 183, 170, 177, 184, 185, 174},
    {174, 175, 176, 177, 186, 187, 188, 189, 190, 191, 192, 193, 194, 195, 196, 197},
    {177, 184, 185, 174, 189, 198, 199, 186, 193, 200, 201, 190, 197, 202, 203, 194},
    {204, 204, 204, 204, 207, 208, 209, 210, 211, 211, 211, 211, 212, 213, 214, 215},
    {204, 204, 204, 204, 210, 217, 218, 219, 211, 211, 211, 211, 215, 220, 221, 222},
    {204, 204, 204, 204, 219, 224, 225, 226, 211, 211, 211, 211, 222, 227, 228, 229},
    {204, 204, 204, 204, 226, 230, 231, 207, 211, 211, 211, 211, 229, 232, 233, 212},
    {212, 213, 214, 215, 234, 235, 236, 237, 238, 239, 240, 241, 242, 243, 244, 245},
    {215, 220, 221, 222, 237, 246, 247, 248, 241, 249, 250, 251, 245, 252, 253, 254},
    {222, 227, 228, 229, 248, 255, 256, 257, 251, 258, 259, 260, 254, 261, 262, 263},
    {229, 232, 233, 212, 257, 264, 265, 234, 260, 266, 267, 238, 263, 268, 269, 242},
    {270, 270, 270, 270, 279, 280, 281, 282, 275, 276, 277, 278, 271, 272, 273, 274},
    {270, 270, 270, 270, 282, 289, 290, 291, 278, 286, 287, 288, 274, 283, 284, 285},
    {270, 270, 270, 270, 291, 298, 299, 300, 288, 295, 296, 297, 285, 292, 293, 294},
    {270, 270, 270, 270, 300, 305, 306, 279, 297, 303, 304, 275, 294, 301, 302, 271},
};

// Newell's 306 control points (x, y, z), Z up.
constexpr float kVertices[306][3] = {
    {1.4f, 0.0f, 2.4f}, {1.4f, -0.784f, 2.4f}, {0.784f, -1.4f, 2.4f},
    {0.0f, -1.4f, 2.4f}, {1.3375f, 0.0f, 2.53125f}, {1.3375f, -0.749f, 2.53125f},
    {0.749f, -1.3375f, 2.53125f}, {0.0f, -1.3375f, 2.53125f}, {1.4375f, 0.0f, 2.53125f},
    {1.4375f, -0.805f, 2.53125f}, {0.805f, -1.4375f, 2.53125f}, {0.0f, -1.4375f, 2.53125f},
    {1.5f, 0.0f, 2.4f}, {1.5f, -0.84f, 2.4f}, {0.84f, -1.5f, 2.4f},
    {0.0f, -1.5f, 2.4f}, {-0.784f, -1.4f, 2.4f}, {-1.4f, -0.784f, 2.4f},
    {-1.4f, 0.0f, 2.4f}, {-0.749f, -1.3375f, 2.53125f}, {-1.3375f, -0.749f, 2.53125f},
    {-1.3375f, 0.0f, 2.53125f}, {-0.805f, -1.4375f, 2.53125f}, {-1.4375f, -0.805f, 2.53125f},
    {-1.4375f, 0.0f, 2.53125f}, {-0.84f, -1.5f, 2.4f}, {-1.5f, -0.84f, 2.4f},
    {-1.5f, 0.0f, 2.4f}, {-1.4f, 0.784f, 2.4f}, {-0.784f, 1.4f, 2.4f},
    {0.0f, 1.4f, 2.4f}, {-1.3375f, 0.749f, 2.53125f}, {-0.749f, 1.3375f, 2.53125f},
    {0.0f, 1.3375f, 2.53125f}, {-1.4375f, 0.805f, 2.53125f}, {-0.805f, 1.4375f, 2.53125f},
    {0.0f, 1.4375f, 2.53125f}, {-1.5f, 0.84f, 2.4f}, {-0.84f, 1.5f, 2.4f},
    {0.0f, 1.5f, 2.4f}, {0.784f, 1.4f, 2.4f}, {1.4f, 0.784f, 2.4f},
    {0.749f, 1.3375f, 2.53125f}, {1.3375f, 0.749f, 2.53125f}, {0.805f, 1.4375f, 2.53125f},
    {1.4375f, 0.805f, 2.53125f}, {0.84f, 1.5f, 2.4f}, {1.5f, 0.84f, 2.4f},
    {1.75f, 0.0f, 1.875f}, {1.75f, -0.98f, 1.875f}, {0.98f, -1.75f, 1.875f},
    {0.0f, -1.75f, 1.875f}, {2.0f, 0.0f, 1.35f}, {2.0f, -1.12f, 1.35f},
    {1.12f, -2.0f, 1.35f}, {0.0f, -2.0f, 1.35f}, {2.0f, 0.0f, 0.9f},
    {2.0f, -1.12f, 0.9f}, {1.12f, -2.0f, 0.9f}, {0.0f, -2.0f, 0.9f},
    {-0.98f, -1.75f, 1.875f}, {-1.75f, -0.98f, 1.875f}, {-1.75f, 0.0f, 1.875f},
    {-1.12f, -2.0f, 1.35f}, {-2.0f, -1.12f, 1.35f}, {-2.0f, 0.0f, 1.35f},
    {-1.12f, -2.0f, 0.9f}, {-2.0f, -1.12f, 0.9f}, {-2.0f, 0.0f, 0.9f},
    {-1.75f, 0.98f, 1.875f}, {-0.98f, 1.75f, 1.875f}, {0.0f, 1.75f, 1.875f},
    {-2.0f, 1.12f, 1.35f}, {-1.12f, 2.0f, 1.35f}, {0.0f, 2.0f, 1.35f},
    {-2.0f, 1.12f, 0.9f}, {-1.12f, 2.0f, 0.9f}, {0.0f, 2.0f, 0.9f},
    {0.98f, 1.75f, 1.875f}, {1.75f, 0.98f, 1.875f}, {1.12f, 2.0f, 1.35f},
    {2.0f, 1.12f, 1.35f}, {1.12f, 2.0f, 0.9f}, {2.0f, 1.12f, 0.9f},
    {2.0f, 0.0f, 0.45f}, {2.0f, -1.12f, 0.45f}, {1.12f, -2.0f, 0.45f},
    {0.0f, -2.0f, 0.45f}, {1.5f, 0.0f, 0.225f}, {1.5f, -0.84f, 0.225f},
    {0.84f, -1.5f, 0.225f}, {0.0f, -1.5f, 0.225f}, {1.5f, 0.0f, 0.15f},
    {1.5f, -0.84f, 0.15f}, {0.84f, -1.5f, 0.15f}, {0.0f, -1.5f, 0.15f},
    {-1.12f, -2.0f, 0.45f}, {-2.0f, -1.12f, 0.45f}, {-2.0f, 0.0f, 0.45f},
    {-0.84f, -1.5f, 0.225f}, {-1.5f, -0.84f, 0.225f}, {-1.5f, 0.0f, 0.225f},
    {-0.84f, -1.5f, 0.15f}, {-1.5f, -0.84f, 0.15f}, {-1.5f, 0.0f, 0.15f},
    {-2.0f, 1.12f, 0.45f}, {-1.12f, 2.0f, 0.45f}, {0.0f, 2.0f, 0.45f},
    {-1.5f, 0.84f, 0.225f}, {-0.84f, 1.5f, 0.225f}, {0.0f, 1.5f, 0.225f},
    {-1.5f, 0.84f, 0.15f}, {-0.84f, 1.5f, 0.15f}, {0.0f, 1.5f, 0.15f},
    {1.12f, 2.0f, 0.45f}, {2.0f, 1.12f, 0.45f}, {0.84f, 1.5f, 0.225f},
    {1.5f, 0.84f, 0.225f}, {0.84f, 1.5f, 0.15f}, {1.5f, 0.84f, 0.15f},
    {-1.6f, 0.0f, 2.025f}, {-1.6f, -0.3f, 2.025f}, {-1.5f, -0.3f, 2.25f},
    {-1.5f, 0.0f, 2.25f}, {-2.3f, 0.0f, 2.025f}, {-2.3f, -0.3f, 2.025f},
    {-2.5f, -0.3f, 2.25f}, {-2.5f, 0.0f, 2.25f}, {-2.7f, 0.0f, 2.025f},
    {-2.7f, -0.3f, 2.025f}, {-3.0f, -0.3f, 2.25f}, {-3.0f, 0.0f, 2.25f},
    {-2.7f, 0.0f, 1.8f}, {-2.7f, -0.3f, 1.8f}, {-3.0f, -0.3f, 1.8f},
    {-3.0f, 0.0f, 1.8f}, {-1.5f, 0.3f, 2.25f}, {-1.6f, 0.3f, 2.025f},
    {-2.5f, 0.3f, 2.25f}, {-2.3f, 0.3f, 2.025f}, {-3.0f, 0.3f, 2.25f},
    {-2.7f, 0.3f, 2.025f}, {-3.0f, 0.3f, 1.8f}, {-2.7f, 0.3f, 1.8f},
    {-2.7f, 0.0f, 1.575f}, {-2.7f, -0.3f, 1.575f}, {-3.0f, -0.3f, 1.35f},
    {-3.0f, 0.0f, 1.35f}, {-2.5f, 0.0f, 1.125f}, {-2.5f, -0.3f, 1.125f},
    {-2.65f, -0.3f, 0.9375f}, {-2.65f, 0.0f, 0.9375f}, {-2.0f, -0.3f, 0.9f},
    {-1.9f, -0.3f, 0.6f}, {-1.9f, 0.0f, 0.6f}, {-3.0f, 0.3f, 1.35f},
    {-2.7f, 0.3f, 1.575f}, {-2.65f, 0.3f, 0.9375f}, {-2.5f, 0.3f, 1.125f},
    {-1.9f, 0.3f, 0.6f}, {-2.0f, 0.3f, 0.9f}, {1.7f, 0.0f, 1.425f},
    {1.7f, -0.66f, 1.425f}, {1.7f, -0.66f, 0.6f}, {1.7f, 0.0f, 0.6f},
    {2.6f, 0.0f, 1.425f}, {2.6f, -0.66f, 1.425f}, {3.1f, -0.66f, 0.825f},
    {3.1f, 0.0f, 0.825f}, {2.3f, 0.0f, 2.1f}, {2.3f, -0.25f, 2.1f},
    {2.4f, -0.25f, 2.025f}, {2.4f, 0.0f, 2.025f}, {2.7f, 0.0f, 2.4f},
    {2.7f, -0.25f, 2.4f}, {3.3f, -0.25f, 2.4f}, {3.3f, 0.0f, 2.4f},
    {1.7f, 0.66f, 0.6f}, {1.7f, 0.66f, 1.425f}, {3.1f, 0.66f, 0.825f},
    {2.6f, 0.66f, 1.425f}, {2.4f, 0.25f, 2.025f}, {2.3f, 0.25f, 2.1f},
    {3.3f, 0.25f, 2.4f}, {2.7f, 0.25f, 2.4f}, {2.8f, 0.0f, 2.475f},
    {2.8f, -0.25f, 2.475f}, {3.525f, -0.25f, 2.49375f}, {3.525f, 0.0f, 2.49375f},
    {2.9f, 0.0f, 2.475f}, {2.9f, -0.15f, 2.475f}, {3.45f, -0.15f, 2.5125f},
    {3.45f, 0.0f, 2.5125f}, {2.8f, 0.0f, 2.4f}, {2.8f, -0.15f, 2.4f},
    {3.2f, -0.15f, 2.4f}, {3.2f, 0.0f, 2.4f}, {3.525f, 0.25f, 2.49375f},
    {2.8f, 0.25f, 2.475f}, {3.45f, 0.15f, 2.5125f}, {2.9f, 0.15f, 2.475f},
    {3.2f, 0.15f, 2.4f}, {2.8f, 0.15f, 2.4f}, {0.0f, 0.0f, 3.15f},
    {0.0f, -0.002f, 3.15f}, {0.002f, 0.0f, 3.15f}, {0.8f, 0.0f, 3.15f},
    {0.8f, -0.45f, 3.15f}, {0.45f, -0.8f, 3.15f}, {0.0f, -0.8f, 3.15f},
    {0.0f, 0.0f, 2.85f}, {0.2f, 0.0f, 2.7f}, {0.2f, -0.112f, 2.7f},
    {0.112f, -0.2f, 2.7f}, {0.0f, -0.2f, 2.7f}, {-0.002f, 0.0f, 3.15f},
    {-0.45f, -0.8f, 3.15f}, {-0.8f, -0.45f, 3.15f}, {-0.8f, 0.0f, 3.15f},
    {-0.112f, -0.2f, 2.7f}, {-0.2f, -0.112f, 2.7f}, {-0.2f, 0.0f, 2.7f},
    {0.0f, 0.002f, 3.15f}, {-0.8f, 0.45f, 3.15f}, {-0.45f, 0.8f, 3.15f},
    {0.0f, 0.8f, 3.15f}, {-0.2f, 0.112f, 2.7f}, {-0.112f, 0.2f, 2.7f},
    {0.0f, 0.2f, 2.7f}, {0.45f, 0.8f, 3.15f}, {0.8f, 0.45f, 3.15f},
    {0.112f, 0.2f, 2.7f}, {0.2f, 0.112f, 2.7f}, {0.4f, 0.0f, 2.55f},
    {0.4f, -0.224f, 2.55f}, {0.224f, -0.4f, 2.55f}, {0.0f, -0.4f, 2.55f},
    {1.3f, 0.0f, 2.55f}, {1.3f, -0.728f, 2.55f}, {0.728f, -1.3f, 2.55f},
    {0.0f, -1.3f, 2.55f}, {1.3f, 0.0f, 2.4f}, {1.3f, -0.728f, 2.4f},
    {0.728f, -1.3f, 2.4f}, {0.0f, -1.3f, 2.4f}, {-0.224f, -0.4f, 2.55f},
    {-0.4f, -0.224f, 2.55f}, {-0.4f, 0.0f, 2.55f}, {-0.728f, -1.3f, 2.55f},
    {-1.3f, -0.728f, 2.55f}, {-1.3f, 0.0f, 2.55f}, {-0.728f, -1.3f, 2.4f},
    {-1.3f, -0.728f, 2.4f}, {-1.3f, 0.0f, 2.4f}, {-0.4f, 0.224f, 2.55f},
    {-0.224f, 0.4f, 2.55f}, {0.0f, 0.4f, 2.55f}, {-1.3f, 0.728f, 2.55f},
    {-0.728f, 1.3f, 2.55f}, {0.0f, 1.3f, 2.55f}, {-1.3f, 0.728f, 2.4f},
    {-0.728f, 1.3f, 2.4f}, {0.0f, 1.3f, 2.4f}, {0.224f, 0.4f, 2.55f},
    {0.4f, 0.224f, 2.55f}, {0.728f, 1.3f, 2.55f}, {1.3f, 0.728f, 2.55f},
    {0.728f, 1.3f, 2.4f}, {1.3f, 0.728f, 2.4f}, {0.0f, 0.0f, 0.0f},
    {1.5f, 0.0f, 0.15f}, {1.5f, 0.84f, 0.15f}, {0.84f, 1.5f, 0.15f},
    {0.0f, 1.5f, 0.15f}, {1.5f, 0.0f, 0.075f}, {1.5f, 0.84f, 0.075f},
    {0.84f, 1.5f, 0.075f}, {0.0f, 1.5f, 0.075f}, {1.425f, 0.0f, 0.0f},
    {1.425f, 0.798f, 0.0f}, {0.798f, 1.425f, 0.0f}, {0.0f, 1.425f, 0.0f},
    {-0.84f, 1.5f, 0.15f}, {-1.5f, 0.84f, 0.15f}, {-1.5f, 0.0f, 0.15f},
    {-0.84f, 1.5f, 0.075f}, {-1.5f, 0.84f, 0.075f}, {-1.5f, 0.0f, 0.075f},
    {-0.798f, 1.425f, 0.0f}, {-1.425f, 0.798f, 0.0f}, {-1.425f, 0.0f, 0.0f},
    {-1.5f, -0.84f, 0.15f}, {-0.84f, -1.5f, 0.15f}, {0.0f, -1.5f, 0.15f},
    {-1.5f, -0.84f, 0.075f}, {-0.84f, -1.5f, 0.075f}, {0.0f, -1.5f, 0.075f},
    {-1.425f, -0.798f, 0.0f}, {-0.798f, -1.425f, 0.0f}, {0.0f, -1.425f, 0.0f},
    {0.84f, -1.5f, 0.15f}, {1.5f, -0.84f, 0.15f}, {0.84f, -1.5f, 0.075f},
    {1.5f, -0.84f, 0.075f}, {0.798f, -1.425f, 0.0f}, {1.425f, -0.798f, 0.0f},
};

using DVec = glm::dvec3;

std::array<double, 4> bernstein(double x) {
    const double y = 1.0 - x;
    return {y * y * y, 3.0 * x * y * y, 3.0 * x * x * y, x * x * x};
}
std::array<double, 4> bernstein_derivative(double x) {
    const double y = 1.0 - x;
    return {-3.0 * y * y, 3.0 * y * y - 6.0 * x * y, 6.0 * x * y - 3.0 * x * x, 3.0 * x * x};
}

struct PatchPoint {
    DVec position, normal;
};

// Evaluates patch P[i][j] at (s, t) (s along i, t along j). Newell's patches
// are wound so that S_s x S_t points into the teapot; the outward normal is
// S_t x S_s. Where a row of control points collapses to one point (the lid
// knob's top and the bottom's centre), S_t vanishes on that edge and the
// normal is the limit along the patch: S_t ~ (s - s_edge) S_st, so S_st
// (with the sign of s - s_edge) takes its place. The same holds with s and t
// exchanged.
PatchPoint evaluate(const DVec (&control)[4][4], double s, double t) {
    const auto bs = bernstein(s), bt = bernstein(t);
    const auto ds = bernstein_derivative(s), dt = bernstein_derivative(t);
    DVec p(0.0), ps(0.0), pt(0.0), pst(0.0);
    for (int i = 0; i < 4; ++i) {
        for (int j = 0; j < 4; ++j) {
            p += bs[i] * bt[j] * control[i][j];
            ps += ds[i] * bt[j] * control[i][j];
            pt += bs[i] * dt[j] * control[i][j];
            pst += ds[i] * dt[j] * control[i][j];
        }
    }
    // A derivative of a patch a few units across is of order one; below this it
    // is the rounding left of an exact zero.
    constexpr double kVanishing = 1e-9;
    if (glm::length(pt) < kVanishing) pt = (s < 0.5 ? 1.0 : -1.0) * pst;
    if (glm::length(ps) < kVanishing) ps = (t < 0.5 ? 1.0 : -1.0) * pst;
    return {p, glm::normalize(glm::cross(pt, ps))};
}

// Merges vertices closer than kWeldDistance. Patches that share a border
// evaluate it from the same control points but in different orders (and often
// in opposite directions), so the copies agree to rounding, not bit for bit.
class Welder {
public:
    uint32_t add(const DVec& p, const DVec& n) {
        const glm::i64vec3 cell = glm::i64vec3(glm::floor(p / kCell));
        for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const auto found = m_cells.find(key(cell + glm::i64vec3(dx, dy, dz)));
                    if (found == m_cells.end()) continue;
                    for (uint32_t index : found->second) {
                        if (glm::length(m_positions[index] - p) < kWeldDistance) {
                            m_normal_sums[index] += n;
                            return index;
                        }
                    }
                }
        const uint32_t index = uint32_t(m_positions.size());
        m_positions.push_back(p);
        m_normal_sums.push_back(n);
        m_cells[key(cell)].push_back(index);
        return index;
    }
    const std::vector<DVec>& positions() const { return m_positions; }
    const std::vector<DVec>& normal_sums() const { return m_normal_sums; }

private:
    static constexpr double kWeldDistance = 1e-7, kCell = 1e-4;
    static uint64_t key(const glm::i64vec3& c) {
        return uint64_t(c.x) * 73856093ULL ^ uint64_t(c.y) * 19349663ULL ^ uint64_t(c.z) * 83492791ULL;
    }
    std::vector<DVec> m_positions, m_normal_sums;
    // Hash collisions only put more candidates in a cell; the distance test decides.
    std::unordered_map<uint64_t, std::vector<uint32_t>> m_cells;
};

// Newell's data is Z up; toonkit is Y up (a rotation about X, so handedness
// and winding are kept).
DVec z_up_to_y_up(const DVec& v) { return {v.x, v.z, -v.y}; }

}  // namespace

Mesh make_teapot_mesh(int divisions) {
    divisions = std::max(divisions, 1);
    const int n = divisions;
    Welder welder;
    MeshVector<uint32_t> indices;
    std::vector<uint32_t> grid(size_t(n + 1) * size_t(n + 1));
    for (const auto& patch : kPatches) {
        DVec control[4][4];
        for (int k = 0; k < 16; ++k) {
            const float* v = kVertices[patch[k] - 1];
            control[k / 4][k % 4] = z_up_to_y_up(DVec(v[0], v[1], v[2]));
        }
        for (int i = 0; i <= n; ++i)
            for (int j = 0; j <= n; ++j) {
                const PatchPoint point = evaluate(control, double(i) / n, double(j) / n);
                grid[i * (n + 1) + j] = welder.add(point.position, point.normal);
            }
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) {
                const uint32_t a = grid[i * (n + 1) + j], b = grid[i * (n + 1) + j + 1];
                const uint32_t c = grid[(i + 1) * (n + 1) + j], d = grid[(i + 1) * (n + 1) + j + 1];
                // b is one step along t and c one along s from a; outward is
                // S_t x S_s, so (a, b, d) and (a, d, c) face out. A cell on a
                // collapsed edge has two welded corners: one of its triangles
                // is a point pair, not a surface, and is left out.
                for (const std::array<uint32_t, 3>& tri : {std::array<uint32_t, 3>{a, b, d},
                                                          std::array<uint32_t, 3>{a, d, c}}) {
                    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) continue;
                    indices.insert(indices.end(), tri.begin(), tri.end());
                }
            }
    }
    Mesh mesh;
    mesh.name = "teapot";
    for (size_t v = 0; v < welder.positions().size(); ++v) {
        mesh.positions.push_back(Vec3(welder.positions()[v]));
        mesh.normals.push_back(Vec3(glm::normalize(welder.normal_sums()[v])));
    }
    mesh.indices = std::move(indices);
    return mesh;
}

Scene make_teapot_scene(int divisions) {
    Scene scene;
    scene.source = "<teapot>";
    Material material;
    material.name = "teapot";
    // A warm glaze (linear RGB), so the ramp's bands read as shades of one
    // colour, as in a cel-painted frame.
    material.base_color = Vec4(0.85f, 0.42f, 0.22f, 1.0f);
    scene.materials.push_back(material);
    Instance instance;
    instance.name = "teapot";
    scene.instances.push_back(instance);
    scene.meshes.push_back(make_teapot_mesh(divisions));
    Vec3 lo, hi;
    scene.bounds(lo, hi);
    // The classic three-quarter view: a little to the spout's side (+X) of the
    // front and some 25 degrees above.
    const float azimuth = glm::radians(30.0f), elevation = glm::radians(25.0f);
    const Vec3 from(std::sin(azimuth) * std::cos(elevation), std::sin(elevation),
                    std::cos(azimuth) * std::cos(elevation));
    Camera camera = frame_bounds(lo, hi, from, 4.0f / 3.0f);
    camera.name = "teapot";
    scene.cameras.push_back(camera);
    scene.lights.push_back(key_light_for(camera));
    return scene;
}

}  // namespace toonkit
