// Plant files (docs/plant-format.md): the simulated actuators of the control loop,
// read and checked here (the Python package calls this reader).
#pragma once

#include <string>

#include "ctrkit/input_error.hpp"
#include "ctrkit/control/simulated_plant.hpp"

namespace ctrkit::control {

/// A plant file that cannot be used; the message names the file, the key and the value.
class PlantFileError : public InputError {
 public:
  using InputError::InputError;
};

/// Reads a plant file: keys missing from it keep PlantSettings' defaults. Refuses
/// non-regular files and files over 1 MiB.
PlantSettings load_plant_file(const std::string& path);

/// Same, from YAML text (`source_name` starts the messages).
PlantSettings parse_plant_yaml(const std::string& text, const std::string& source_name);

}  // namespace ctrkit::control
