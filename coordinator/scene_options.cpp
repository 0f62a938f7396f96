#include "scene_options.h"

#include <chrono>

#include <spdlog/spdlog.h>

#include "loaders/scene_source.h"
#include "util/parse.h"

namespace tessera {

void addReplicateOption(CLI::App& command, SceneOptions& options)
{
    command.add_option("--replicate", options.replicate, "Lay the scene out as an RxC array of copies (e.g. 5x7)");
}

Scene loadSceneFromOptions(const SceneOptions& options)
{
    auto [rows, cols] = parseExtent(options.replicate, "--replicate");
    auto start = std::chrono::steady_clock::now();
    spdlog::info("loading scene {}", options.spec);
    Scene scene = loadScene(options.spec);
    replicateScene(scene, rows, cols);
    double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    spdlog::info("scene ready in {:.2f} s: {} objects, {} meshes", seconds, scene.objects.size(), scene.meshes.size());
    return scene;
}

}  // namespace tessera
