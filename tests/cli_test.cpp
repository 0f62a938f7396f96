// The tessera executable as a user runs it: real processes, exit codes, one-line errors.
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "util/image.h"

namespace tessera {
namespace {

struct ProcessResult {
    int exit_code = -1;
    std::string out;
    std::string err;
};

std::string slurp(const std::filesystem::path& path)
{
    std::ifstream in(path);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Forks and execs the tessera binary with `args`, capturing stdout and stderr in files.
ProcessResult runTessera(const std::vector<std::string>& args)
{
    auto dir = std::filesystem::temp_directory_path() / ("tessera-cli-" + std::to_string(getpid()));
    std::filesystem::create_directories(dir);
    auto out_path = dir / "out.txt", err_path = dir / "err.txt";
    pid_t pid = fork();
    if (pid == 0) {
        if (!std::freopen(out_path.c_str(), "w", stdout) || !std::freopen(err_path.c_str(), "w", stderr)) _exit(127);
        std::vector<char*> argv;
        std::string exe = TESSERA_EXECUTABLE;
        argv.push_back(exe.data());
        std::vector<std::string> copy = args;
        for (auto& a : copy) argv.push_back(a.data());
        argv.push_back(nullptr);
        execv(exe.c_str(), argv.data());
        _exit(127);
    }
    int status = 0;
    waitpid(pid, &status, 0);
    ProcessResult run;
    run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    run.out = slurp(out_path);
    run.err = slurp(err_path);
    return run;
}

std::filesystem::path tempFile(const std::string& name, const std::string& content)
{
    auto path = std::filesystem::temp_directory_path() / ("tessera-cli-" + std::to_string(getpid()) + "-" + name);
    std::ofstream(path) << content;
    return path;
}

// The error line is the only line on stderr (logging is switched off).
void expectOneLineError(const ProcessResult& run, const std::string& must_contain)
{
    EXPECT_EQ(run.exit_code, 2) << run.err;
    EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
    EXPECT_NE(run.err.find(must_contain), std::string::npos) << run.err;
    EXPECT_NE(run.err.find("error"), std::string::npos) << run.err;
}

TEST(Cli, InfoPrintsTheTriangleCountAsAPlainNumber)
{
    ProcessResult run = runTessera({"--log-level", "off", "info", "plant:300K"});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    std::smatch m;
    ASSERT_TRUE(std::regex_search(run.out, m, std::regex(R"((\d+) triangles)"))) << run.out;
    uint64_t triangles = std::stoull(m[1]);
    EXPECT_GE(triangles, 300'000u);
    EXPECT_LE(triangles, 330'000u);
    for (const char* field : {"objects", "vertices", "bounds", "memory"}) EXPECT_NE(run.out.find(field), std::string::npos) << field;
}

TEST(Cli, InfoOfReplicatedSceneMultipliesObjects)
{
    ProcessResult one = runTessera({"--log-level", "off", "info", "plant:100K"});
    ProcessResult six = runTessera({"--log-level", "off", "info", "plant:100K", "--replicate", "2x3"});
    ASSERT_EQ(one.exit_code, 0);
    ASSERT_EQ(six.exit_code, 0);
    std::smatch a, b;
    std::regex triangles(R"((\d+) triangles)");
    ASSERT_TRUE(std::regex_search(one.out, a, triangles));
    ASSERT_TRUE(std::regex_search(six.out, b, triangles));
    EXPECT_EQ(std::stoull(b[1]), 6 * std::stoull(a[1]));
}

TEST(Cli, MalformedGltfExitsWithCode2AndOneLineNamingTheFile)
{
    auto path = tempFile("broken.gltf", R"({"asset": {"version": "2.0"}, "meshes": [ {"primitives": )");
    expectOneLineError(runTessera({"--log-level", "off", "info", path.string()}), path.string());
}

TEST(Cli, MalformedGltfIsAlsoAnErrorForRender)
{
    auto path = tempFile("wrong-types.gltf", R"({"asset": {"version": "2.0"}, "scene": "zero", "nodes": 5})");
    expectOneLineError(runTessera({"--log-level", "off", "render", "--scene", path.string(), "--out", "/tmp/x.png"}),
                       path.string());
}

TEST(Cli, MissingFileAndBadSpecsAreOneLineErrors)
{
    expectOneLineError(runTessera({"--log-level", "off", "info", "/nonexistent/model.glb"}), "/nonexistent/model.glb");
    expectOneLineError(runTessera({"--log-level", "off", "info", "plant:lots"}), "plant:lots");
    expectOneLineError(runTessera({"--log-level", "off", "info", "plant:10M", "--replicate", "0x3"}), "--replicate");
    auto text = tempFile("scene.obj", "v 0 0 0\n");
    expectOneLineError(runTessera({"--log-level", "off", "info", text.string()}), ".obj");
}

TEST(Cli, BadRenderOptionsAreOneLineErrors)
{
    expectOneLineError(runTessera({"--log-level", "off", "render", "--scene", "plant:10K", "--width", "64", "--height", "64",
                                   "--region", "60,0,10,10"}),
                       "--region");
    expectOneLineError(runTessera({"--log-level", "off", "render", "--scene", "plant:10K", "--camera", "1,2,3"}), "--camera");
    expectOneLineError(runTessera({"--log-level", "off", "render", "--scene", "plant:10K", "--out", "/nonexistent/dir/x.png"}),
                       "/nonexistent/dir");
    ProcessResult unknown = runTessera({"render", "--no-such-option"});
    EXPECT_EQ(unknown.exit_code, 2);
}

TEST(Cli, RenderWritesAPngOfTheRequestedSize)
{
    auto out = std::filesystem::temp_directory_path() / ("tessera-cli-" + std::to_string(getpid()) + "-frame.png");
    std::filesystem::remove(out);
    ProcessResult run = runTessera({"--log-level", "warn", "render", "--scene", "plant:100K", "--width", "96", "--height", "64",
                          "--out", out.string(), "--validation"});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_NE(run.out.find("triangles"), std::string::npos);
    ImageRgba8 image = readPng(out);
    EXPECT_EQ(image.width, 96u);
    EXPECT_EQ(image.height, 64u);
}

}  // namespace
}  // namespace tessera
