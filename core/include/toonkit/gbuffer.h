// toonkit/gbuffer.h: the rasterizer's output, one Plane per channel.
//
// Channel names are EXR layer-style (docs/design.md): Z, N.X N.Y N.Z, Nv.X Nv.Y
// Nv.Z, albedo.R albedo.G albedo.B, uv.U uv.V, id.object, id.material,
// motion.X motion.Y motion.Z motion.W (toonkit/motion.h), NdotL, A.
// NdotL is not rasterized: the pipeline works it out from N and Z and the
// scene's lights (light_cosine_plane, toonkit/shading.h).
// Plugins ask for channel *groups* ("Z", "N", "Nv", "albedo", "uv", "id",
// "motion", "NdotL", "A");
// a group stands for all of its channels. Ids are stored as floats holding
// exact integers (exact up to 2^24).
#pragma once

#include "toonkit/image.h"

#include <map>
#include <set>
#include <string>
#include <vector>

namespace toonkit {

// The channel groups a G-buffer can hold, in output order.
const std::vector<std::string>& channel_groups();
// "N" -> {"N.X", "N.Y", "N.Z"}; throws toonkit::Error for an unknown group.
const std::vector<std::string>& channels_of(const std::string& group);
// True when `name` is a group name.
bool is_channel_group(const std::string& name);
// True for the groups the rasterizer writes: every one but NdotL.
bool is_rasterized(const std::string& group);


using ChannelSet = std::set<std::string>;  // of group names

// What "every channel" is for an AOV file (--aovs, Python's aovs=True): every
// group, but motion for a still (it has none: 0 everywhere; a shot has it).
ChannelSet all_aov_groups(bool shot);

class GBuffer {
public:
    GBuffer() = default;
    GBuffer(int width, int height) : m_width(width), m_height(height) {}

    int width() const { return m_width; }
    int height() const { return m_height; }

    // Allocates every channel of `group` (filled with its background value).
    void add_group(const std::string& group);
    // Adds every channel of `group` with unspecified contents, for a writer
    // that sets every pixel (the rasterizer). The planes come from earlier
    // G-buffers that no one holds any more, when there are some of this size:
    // fresh memory costs a page fault per page on first touch, far more than
    // the frame's own writes (see PixelAllocator).
    void add_group_for_overwrite(const std::string& group);
    bool has(const std::string& channel) const { return m_planes.count(channel) != 0; }
    bool has_group(const std::string& group) const;
    Plane& plane(const std::string& channel);              // throws when absent
    const Plane& plane(const std::string& channel) const;  // throws when absent
    const std::map<std::string, Plane>& planes() const { return m_planes; }
    std::map<std::string, Plane>& planes() { return m_planes; }

    // Background value of a channel: 0 for all but Z, which is +inf (no
    // surface). Filters must treat Z = inf as "background", never subtract it.
    static float background_value(const std::string& channel);

private:
    int m_width = 0, m_height = 0;
    std::map<std::string, Plane> m_planes;
};

}  // namespace toonkit
