#include "wall_runs.h"

#include <unistd.h>

#include <fstream>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "util/image.h"

namespace tessera {

namespace fs = std::filesystem;

std::vector<std::map<std::string, std::string>> readCsv(const fs::path& file)
{
    std::ifstream in(file);
    std::string line, field;
    std::getline(in, line);
    std::vector<std::string> names;
    for (std::istringstream header(line); std::getline(header, field, ',');) names.push_back(field);
    std::vector<std::map<std::string, std::string>> rows;
    while (std::getline(in, line)) {
        std::map<std::string, std::string> row;
        std::istringstream fields(line);
        for (size_t i = 0; i < names.size() && std::getline(fields, field, ','); ++i) row[names[i]] = field;
        rows.push_back(row);
    }
    return rows;
}

std::vector<std::map<std::string, double>> readStatsColumns(const fs::path& file)
{
    std::vector<std::map<std::string, double>> rows;
    for (const auto& text : readCsv(file)) {
        std::map<std::string, double> row;
        for (const auto& [name, value] : text) {
            char* end = nullptr;
            double v = std::strtod(value.c_str(), &end);
            row[name] = end && *end == '\0' && !value.empty() ? v : 0.0;
        }
        rows.push_back(row);
    }
    return rows;
}

bool waitForLog(const TesseraProcess& process, const std::string& text, std::chrono::milliseconds timeout)
{
    auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
        if (process.err().find(text) != std::string::npos) return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return process.err().find(text) != std::string::npos;
}

fs::path singleWorkerFrames(const std::string& scene, uint32_t width, uint32_t height, uint64_t frames)
{
    static std::map<std::string, fs::path> made;
    std::string key = fmt::format("{}-{}x{}-{}", scene, width, height, frames);
    if (auto it = made.find(key); it != made.end()) return it->second;
    fs::path dir = fs::temp_directory_path() / fmt::format("tessera-test-{}-reference-{}", getpid(), made.size());
    fs::remove_all(dir);
    fs::create_directories(dir);
    ProcessResult run = runTessera({"--log-level", "warn", "render", "--scene", scene, "--workers", "1", "--tile",
                                    fmt::format("{}x{}", width, height), "--frames", std::to_string(frames), "--save-frames",
                                    "all", "--out", dir.string()});
    EXPECT_EQ(run.exit_code, 0) << run.err;
    made[key] = dir;
    return dir;
}

uint64_t differingFrames(const fs::path& a, const fs::path& b, uint64_t frames)
{
    uint64_t differing = 0;
    for (uint64_t f = 0; f < frames; ++f) {
        std::string name = fmt::format("wall-{:04}.png", f);
        if (!fs::exists(a / name) || !fs::exists(b / name)) {
            ++differing;
            continue;
        }
        if (compareImages(readPng(a / name), readPng(b / name)).differing_pixels != 0) ++differing;
    }
    return differing;
}

}  // namespace tessera
