// The benches draw through a worker process (the render service): the coordinator never maps
// a Vulkan driver, a killed render worker ends the bench with one line, Ctrl-C ends it
// cleanly, and a machine without a Vulkan driver is a device error (exit code 3), not bad input.
#include <signal.h>

#include <chrono>
#include <fstream>
#include <regex>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "tessera_process.h"
#include "wall_runs.h"

namespace tessera {
namespace {

using namespace std::chrono_literals;

const std::vector<std::string> kLongBench{"--log-level", "info", "bench", "quality", "--scene", "plant:300K", "--no-cache",
                                          "--screen", "320x180", "--frames", "400"};

// The child of `pid` started as `tessera-worker --serve`, waited for up to a minute; -1 if none.
pid_t renderWorkerOf(pid_t pid)
{
    auto deadline = std::chrono::steady_clock::now() + 60s;
    while (std::chrono::steady_clock::now() < deadline) {
        for (pid_t child : childProcesses(pid))
            if (slurp("/proc/" + std::to_string(child) + "/cmdline").find(std::string("--serve\0", 8)) != std::string::npos) return child;
        std::this_thread::sleep_for(20ms);
    }
    return -1;
}

bool mapsVulkan(pid_t pid)
{
    std::ifstream maps("/proc/" + std::to_string(pid) + "/maps");
    for (std::string line; std::getline(maps, line);)
        if (line.find("libvulkan") != std::string::npos || line.find("libvulkan_lvp") != std::string::npos) return true;
    return false;
}

TEST(BenchIsolation, TheCoordinatorMapsNoVulkanWhileItsWorkerDraws)
{
    TesseraProcess bench(kLongBench);
    ASSERT_TRUE(waitForLog(bench, "full detail", 120s)) << bench.err();
    pid_t worker = renderWorkerOf(bench.pid());
    ASSERT_GT(worker, 0);
    EXPECT_TRUE(mapsVulkan(worker)) << "the render worker should hold the device";
    EXPECT_FALSE(mapsVulkan(bench.pid())) << "the coordinator mapped a Vulkan library";
    kill(bench.pid(), SIGINT);
    ProcessResult result = bench.wait(30s);
    EXPECT_EQ(result.exit_code, 130) << result.err;
    EXPECT_EQ(lastLine(result.err), "tessera: interrupted");
    EXPECT_FALSE(processRunning(worker));
    EXPECT_TRUE(segmentsOf(bench.pid()).empty());
}

TEST(BenchIsolation, AKilledRenderWorkerEndsTheBenchWithOneLine)
{
    TesseraProcess bench(kLongBench);
    ASSERT_TRUE(waitForLog(bench, "full detail", 120s)) << bench.err();
    pid_t worker = renderWorkerOf(bench.pid());
    ASSERT_GT(worker, 0);
    ASSERT_EQ(kill(worker, SIGKILL), 0);
    ProcessResult result = bench.wait(30s);
    EXPECT_EQ(result.exit_code, 1) << result.err;
    EXPECT_TRUE(std::regex_search(lastLine(result.err), std::regex(R"(^tessera: error: the render worker \(pid [0-9]+\) was killed by signal 9)")))
        << result.err;
    EXPECT_TRUE(segmentsOf(bench.pid()).empty());
}

TEST(BenchIsolation, NoVulkanDriverIsADeviceErrorForBenchesAndWalls)
{
    for (const std::vector<std::string>& args :
         {std::vector<std::string>{"--log-level", "off", "bench", "raster", "--scene", "plant:10K", "--width", "32", "--height", "32"},
          std::vector<std::string>{"--log-level", "off", "render", "--scene", "plant:10K", "--tile", "32x32", "--restarts", "0"}}) {
        TesseraProcess run(args, {"VK_ICD_FILENAMES=/nonexistent/icd.json", "VK_DRIVER_FILES=/nonexistent/icd.json"});
        ProcessResult result = run.wait(60s);
        EXPECT_EQ(result.exit_code, 3) << args[2] << ": " << result.err;
        EXPECT_NE(lastLine(result.err).find("tessera: device error:"), std::string::npos) << result.err;
        EXPECT_NE(lastLine(result.err).find("no Vulkan driver found"), std::string::npos) << result.err;
        EXPECT_TRUE(segmentsOf(run.pid()).empty());
    }
}

// bench raster draws the whole scene at full detail in one frame, through the worker.
TEST(BenchIsolation, BenchRasterDrawsEveryTriangleOfTheScene)
{
    ProcessResult info = runTessera({"--log-level", "off", "info", "plant:40K", "--no-cache"});
    ASSERT_EQ(info.exit_code, 0) << info.err;
    std::smatch m;
    ASSERT_TRUE(std::regex_search(info.out, m, std::regex(R"(triangles:? +([0-9,]+))"))) << info.out;
    std::string triangles = std::regex_replace(m[1].str(), std::regex(","), "");
    ProcessResult raster = runTessera({"--log-level", "off", "bench", "raster", "--scene", "plant:40K", "--no-cache", "--width", "64",
                                       "--height", "48", "--frames", "2"});
    ASSERT_EQ(raster.exit_code, 0) << raster.err;
    EXPECT_NE(raster.out.find("triangles=" + triangles + " "), std::string::npos) << raster.out << info.out;
    EXPECT_NE(raster.out.find("frames=2 "), std::string::npos) << raster.out;
}

}  // namespace
}  // namespace tessera
