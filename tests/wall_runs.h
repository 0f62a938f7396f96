#pragma once
// Shared by the tests that run whole walls as a user would: reading what a run wrote,
// waiting for what it logs, comparing its saved frames with a single worker's.

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "tessera_process.h"

namespace tessera {

// Every row of a CSV file (a --stats file or its faults file) as column name -> text.
std::vector<std::map<std::string, std::string>> readCsv(const std::filesystem::path& file);
// The same with every value as a number (text columns read as 0).
std::vector<std::map<std::string, double>> readStatsColumns(const std::filesystem::path& file);

// Waits up to `timeout` until what the process wrote to stderr contains `text`; false if not.
bool waitForLog(const TesseraProcess& process, const std::string& text, std::chrono::milliseconds timeout);

// Frames [0, frames) of the single-worker render of `scene` on a width x height screen along
// the default walkthrough, saved as DIR/wall-FRAME.png: made once per test program and kept.
std::filesystem::path singleWorkerFrames(const std::string& scene, uint32_t width, uint32_t height, uint64_t frames);

// How many of frames [0, frames) differ between two directories of wall-FRAME.png (a
// missing file counts as different).
uint64_t differingFrames(const std::filesystem::path& a, const std::filesystem::path& b, uint64_t frames);

}  // namespace tessera
