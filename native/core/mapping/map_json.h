// Rig map files: the JSON form of a map ("format": "dancelm-rig-map", "version": 1;
// docs/FORMAT.md, "Rig maps"), as the add-on saves them and `--map FILE.json` reads them.
#pragma once
#include <string>
#include <vector>

#include "mapping/skeleton_map.h"

namespace dancelm {

constexpr const char* kRigMapFormat = "dancelm-rig-map";
constexpr int kRigMapVersion = 1;

// A map from its JSON text. With `joint_names`, every joint it names must be one of them.
// Throws dancelm::Error naming `what` and the field that is wrong. The frame (axes, unit) is
// the file's when it gives "axis_conversion" and "unit_scale" (has_rest_frame), else unset.
SkeletonMap parse_rig_map(const std::string& text, const std::string& what,
                          const std::vector<std::string>* joint_names = nullptr);
// read + parse_rig_map; an unreadable file is an Error naming it.
SkeletonMap read_rig_map(const std::string& path,
                         const std::vector<std::string>* joint_names = nullptr);

}  // namespace dancelm
