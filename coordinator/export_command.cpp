#include "export_command.h"

#include <filesystem>
#include <memory>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "loaders/gltf_writer.h"
#include "scene_options.h"
#include "util/error.h"

namespace tessera {

namespace {

struct ExportOptions {
    SceneOptions scene;
    std::string out;
    bool flatten = false;
};

void runExport(const ExportOptions& options)
{
    std::filesystem::path out(options.out);
    if (out.extension() != ".glb" && out.extension() != ".gltf")
        failInput("-o {}: expected a .glb or .gltf file name", options.out);
    Scene scene = loadSceneFromOptions(options.scene);
    if (options.flatten) scene = flattenInstances(scene.view());
    SceneView view = scene.view();
    spdlog::info("writing {}", options.out);
    writeGltf(view, out);
    fmt::print("wrote {} ({} triangles, {} bytes)\n", std::filesystem::absolute(out).string(), computeStats(view).triangles,
               std::filesystem::file_size(out));
}

}  // namespace

void addExportCommand(CLI::App& app)
{
    auto options = std::make_shared<ExportOptions>();
    CLI::App* command = app.add_subcommand("export", "Write a scene as glTF 2.0");
    command->add_option("scene", options->scene.spec, "Scene spec or file")->required();
    addReplicateOption(*command, options->scene);
    options->scene.preprocess = false;  // glTF holds no LOD
    command->add_option("-o,--out", options->out, "Output .glb or .gltf")->required();
    command->add_flag("--flatten", options->flatten, "Give every object its own copy of its mesh, as most CAD exports do");
    command->callback([options] { runExport(*options); });
}

}  // namespace tessera
