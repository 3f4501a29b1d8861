// The parse step the two architectures' model_config readers share (model_config.cpp,
// frame_config.cpp): the metadata value as a JSON object, or an error naming `what`.
#pragma once
#include <nlohmann/json.hpp>
#include <string>

namespace dancelm {

nlohmann::json parse_model_config(const std::string& json_text, const std::string& what);

}  // namespace dancelm
