// Loading a CanMap from a TOML file, and writing the DBC file that describes a map's
// frames (host only; the MCU builds its map in code).
//
//   sensors = 12                 # required: sensors 0..n-1
//   sample_period_us = 64000     # nominal period (0 or absent: inferred from timestamps)
//   layout = "classic"           # "classic" or "fd": frames generated as in
//   base_id = 0x100              #   default_map(), when there is no [[frame]]
//   schema_base_id = 0x500       # schema frames base .. base + 0x1F
//   schema_extended = false
//   [[frame]]                    # or list every sample frame:
//   id = 0x120                   #   identifier
//   extended = false             #   29-bit identifier
//   fd = false                   #   CAN FD (up to 42 samples); brs = true for bit rate switch
//   sensors = [3, 2, 1, 0]       #   the sensor on each channel, in wire order
//
// Unknown keys are errors: a misspelt key would otherwise be silently ignored.
// Allocates while loading; never afterwards.
#pragma once

#include <span>
#include <string>

#include "hal/can_protocol/can_map.hpp"

namespace bodyschema::hal::can {

/// Loads and validates `path`. False with `error` naming the file, the key and the
/// problem; `out` is then unchanged.
bool load_can_map(const std::string& path, CanMap& out, std::string& error);

/// The same from TOML text (`name` is used in messages).
bool parse_can_map(const std::string& text, const std::string& name, CanMap& out, std::string& error);

/// A DBC file (Vector CANdb++ text) describing `sample_frames` and the schema frames at
/// `schema_base_id`. Sample signals are named after the sensor they carry.
std::string dbc_text(std::span<const SampleFrameSpec> sample_frames, std::uint32_t schema_base_id,
                     bool schema_extended);

/// The DBC of one map.
std::string dbc_text(const CanMap& map);

/// The DBC shipped as hal/can_protocol/bodyschema.dbc: the default classic and CAN FD
/// maps of 64 sensors (so any sensor count's default frames are a prefix of it, with
/// the last frame shorter when the count is not a multiple of 4 or 42).
std::string default_dbc_text();

}  // namespace bodyschema::hal::can
