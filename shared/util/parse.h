#pragma once
// Parsers for command-line values; each throws InputError naming what was expected.

#include <cstdint>
#include <string_view>
#include <utility>

namespace tessera {

// "500K", "2M", "1.5G", "200m", "1234" -> a count (K = 10^3, M = 10^6, G = 10^9).
uint64_t parseCount(std::string_view text, std::string_view what);

// "512M", "2G", "1.5GiB", "300000000" -> bytes (K, M, G, T: powers of 1024; an optional B or iB).
uint64_t parseBytes(std::string_view text, std::string_view what);

// A triangle budget N: "full" -> UINT64_MAX (everything: lod/lod_selection.h's kFullDetail),
// otherwise a positive count as parseCount reads it.
uint64_t parseTriangleBudget(std::string_view text, std::string_view what);

// "1920x1080" -> {1920, 1080}; both > 0.
std::pair<uint32_t, uint32_t> parseExtent(std::string_view text, std::string_view what);

}  // namespace tessera
