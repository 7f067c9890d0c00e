// texture.cpp: texture lookup with glTF's sampler semantics.
#include "toonkit/scene.h"

#include <algorithm>
#include <cmath>

namespace toonkit {
namespace {

// Reduces a texture coordinate to one period of its wrap mode before it is
// scaled to texels, so that coordinates far outside [0, 1] neither overflow an
// int nor lose the fraction; NaN and infinity read as 0.
double reduce(double u, Wrap wrap) {
    if (!std::isfinite(u)) return 0.0;
    switch (wrap) {
        case Wrap::Repeat: return u - std::floor(u);
        case Wrap::MirroredRepeat: return u - 2.0 * std::floor(0.5 * u);
        case Wrap::ClampToEdge: return std::clamp(u, -1.0, 2.0);
    }
    return 0.0;
}

// Maps any texel index to one inside [0, size).
int wrap_index(long long i, int size, Wrap wrap) {
    switch (wrap) {
        case Wrap::Repeat: return int(((i % size) + size) % size);
        case Wrap::MirroredRepeat: {
            const long long period = 2LL * size;
            const long long m = ((i % period) + period) % period;
            return int(m < size ? m : period - 1 - m);
        }
        case Wrap::ClampToEdge: return int(std::clamp<long long>(i, 0, size - 1));
    }
    return 0;
}

}  // namespace

Vec4 Texture::sample(Vec2 uv) const {
    // A texture without pixels multiplies the base colour by one: it changes nothing.
    if (width <= 0 || height <= 0 || rgba.size() < size_t(width) * size_t(height) * 4)
        return Vec4(1.0f);
    auto texel = [&](int x, int y) {
        const float* p = rgba.data() + (size_t(y) * size_t(width) + size_t(x)) * 4;
        return Vec4(p[0], p[1], p[2], p[3]);
    };
    const double u = reduce(uv.x, wrap_s) * width;
    const double v = reduce(uv.y, wrap_t) * height;
    if (filter == Filter::Nearest) {
        return texel(wrap_index((long long)std::floor(u), width, wrap_s),
                     wrap_index((long long)std::floor(v), height, wrap_t));
    }
    // Texel centres sit at half-integers: sample between the four nearest.
    const double x = u - 0.5, y = v - 0.5;
    const double x0 = std::floor(x), y0 = std::floor(y);
    const float fx = float(x - x0), fy = float(y - y0);
    const int xa = wrap_index((long long)x0, width, wrap_s), xb = wrap_index((long long)x0 + 1, width, wrap_s);
    const int ya = wrap_index((long long)y0, height, wrap_t), yb = wrap_index((long long)y0 + 1, height, wrap_t);
    const Vec4 top = glm::mix(texel(xa, ya), texel(xb, ya), fx);
    const Vec4 bottom = glm::mix(texel(xa, yb), texel(xb, yb), fx);
    return glm::mix(top, bottom, fy);
}

}  // namespace toonkit
