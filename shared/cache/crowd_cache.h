#pragma once
// Prepared characters kept between runs (crowd/crowd_assets.h), as static scenes are
// (source/cached_scene.h): a file named by the hash of the characters it was prepared from and of
// the preparation's version, `crowd-HASH.tcrowd` in the scene cache's directory.
//
// Format: a header (magic, version, the input hash, the payload's size and XXH3 checksum), then
// the payload: counts, then each array in turn (names, characters, clips, weights, charts, pose
// matrices, and the characters' meshes with their geometry and LOD arrays). A reader trusts
// nothing before the checksum, every count against the payload's size, and the assets' and LOD
// invariants (validateLod, validateCrowdAssets); a file that fails is rebuilt, never used in part.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>

#include "crowd/character.h"
#include "crowd/crowd_assets.h"

namespace tessera {

inline constexpr uint32_t kCrowdPrepareVersion = 1;  // bump when preparation's output changes

// The hash of what preparing `characters` depends on: their every field, the preparation's and
// the simplifier's versions.
uint64_t charactersHash(std::span<const Character> characters);

std::filesystem::path crowdCachePath(const std::filesystem::path& dir, uint64_t hash);

// Writes `assets` prepared from input `hash` to `file` (through a temporary file renamed into
// place). Returns false, with `error`, when it cannot be written.
bool writeCrowdCache(const std::filesystem::path& file, uint64_t hash, const CrowdAssets& assets, std::string& error);

// The assets in `file` if it holds valid ones prepared from `hash`; otherwise nothing, with why
// in `problem` (empty when the file does not exist).
std::optional<CrowdAssets> readCrowdCache(const std::filesystem::path& file, uint64_t hash, std::string& problem);

}  // namespace tessera
