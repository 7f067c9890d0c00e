// gbuffer.cpp: the channel groups and the G-buffer's planes.
#include "toonkit/gbuffer.h"

#include "toonkit/error.h"

#include "memory/pixel_pool.h"

#include <limits>

namespace toonkit {

namespace {

struct GroupTable {
    std::vector<std::string> groups;
    std::map<std::string, std::vector<std::string>> channels;
};

const GroupTable& group_table() {
    static const GroupTable table = [] {
        GroupTable t;
        const std::vector<std::pair<std::string, std::vector<std::string>>> rows = {
            {"Z", {"Z"}},
            {"N", {"N.X", "N.Y", "N.Z"}},
            {"Nv", {"Nv.X", "Nv.Y", "Nv.Z"}},
            {"albedo", {"albedo.R", "albedo.G", "albedo.B"}},
            {"uv", {"uv.U", "uv.V"}},
            {"id", {"id.object", "id.material"}},
            {"motion", {"motion.X", "motion.Y", "motion.Z", "motion.W"}},
            {"NdotL", {"NdotL"}},
            {"A", {"A"}},
        };
        for (const auto& [group, channels] : rows) {
            t.groups.push_back(group);
            t.channels[group] = channels;
        }
        return t;
    }();
    return table;
}

}  // namespace

const std::vector<std::string>& channel_groups() { return group_table().groups; }

const std::vector<std::string>& channels_of(const std::string& group) {
    const GroupTable& table = group_table();
    auto it = table.channels.find(group);
    if (it == table.channels.end()) {
        std::string known;
        for (const std::string& g : table.groups) known += (known.empty() ? "" : ", ") + g;
        throw Error(located("", "channel group '" + group + "'", "unknown (known groups: " + known + ")"));
    }
    return it->second;
}

bool is_channel_group(const std::string& name) { return group_table().channels.count(name) != 0; }

bool is_rasterized(const std::string& group) { return group != "NdotL"; }

ChannelSet all_aov_groups(bool shot) {
    ChannelSet groups;
    for (const std::string& g : channel_groups())
        if (shot || g != "motion") groups.insert(g);
    return groups;
}

void GBuffer::add_group(const std::string& group) {
    for (const std::string& channel : channels_of(group)) {
        if (!has(channel)) m_planes.emplace(channel, Plane(m_width, m_height, background_value(channel)));
    }
}

void GBuffer::add_group_for_overwrite(const std::string& group) {
    for (const std::string& channel : channels_of(group)) {
        if (!has(channel)) m_planes.emplace(channel, reusable_plane(m_width, m_height));
    }
}

bool GBuffer::has_group(const std::string& group) const {
    for (const std::string& channel : channels_of(group)) {
        if (!has(channel)) return false;
    }
    return true;
}

Plane& GBuffer::plane(const std::string& channel) {
    auto it = m_planes.find(channel);
    if (it == m_planes.end()) throw Error(located("", "G-buffer", "no channel '" + channel + "'"));
    return it->second;
}

const Plane& GBuffer::plane(const std::string& channel) const {
    auto it = m_planes.find(channel);
    if (it == m_planes.end()) throw Error(located("", "G-buffer", "no channel '" + channel + "'"));
    return it->second;
}

float GBuffer::background_value(const std::string& channel) {
    return channel == "Z" ? std::numeric_limits<float>::infinity() : 0.0f;
}

}  // namespace toonkit
