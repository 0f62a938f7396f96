// The architecture's boundaries, read from the tree's own #include lines (docs/architecture.md,
// "Boundaries"): shared/ includes nothing of the coordinator or the worker, the coordinator
// nothing of the worker, the transport nothing above util/, and no two modules include each
// other, directly or around a loop. A module is coordinator/, worker/ or one folder of shared/.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace tessera {
namespace {

namespace fs = std::filesystem;

struct Include {
    std::string from, to;  // files, relative to the source tree
};

const fs::path kRoot = TESSERA_SOURCE_DIR;

std::string moduleOf(const std::string& file)
{
    if (file.starts_with("shared/")) {
        size_t slash = file.find('/', 7);
        return slash == std::string::npos ? "shared" : file.substr(0, slash);
    }
    return file.substr(0, file.find('/'));
}

// Every quoted #include of the three trees that names one of their files, resolved as the
// build resolves it: beside the including file first, then shared/ and the file's own folder.
std::vector<Include> includes()
{
    std::vector<std::string> files;
    for (const char* top : {"shared", "coordinator", "worker"})
        for (const fs::directory_entry& e : fs::recursive_directory_iterator(kRoot / top)) {
            std::string ext = e.path().extension().string();
            if (e.is_regular_file() && (ext == ".h" || ext == ".cpp")) files.push_back(fs::relative(e.path(), kRoot).string());
        }
    std::set<std::string> known(files.begin(), files.end());
    const std::regex include(R"(^\s*#\s*include\s*\"([^\"]+)\")");
    std::vector<Include> out;
    for (const std::string& file : files) {
        std::ifstream in(kRoot / file);
        for (std::string line; std::getline(in, line);) {
            std::smatch m;
            if (!std::regex_search(line, m, include)) continue;
            const std::string name = m[1].str();
            for (const fs::path& base : {fs::path(file).parent_path(), fs::path("shared"), fs::path(file.substr(0, file.find('/')))}) {
                std::string candidate = (base / name).lexically_normal().string();
                if (known.count(candidate)) {
                    out.push_back({file, candidate});
                    break;
                }
            }
        }
    }
    return out;
}

TEST(IncludeGraph, TheTreeHasIncludesToCheck)
{
    // Guards the tests below against passing on an empty or misread tree.
    std::vector<Include> all = includes();
    EXPECT_GT(all.size(), 500u);
    std::set<std::string> modules;
    for (const Include& i : all) modules.insert(moduleOf(i.from));
    for (const char* m : {"coordinator", "worker", "shared/scene", "shared/transport", "shared/wall", "shared/lod"})
        EXPECT_TRUE(modules.count(m)) << m;
}

TEST(IncludeGraph, SharedIncludesNeitherCoordinatorNorWorker)
{
    for (const Include& i : includes())
        if (i.from.starts_with("shared/")) {
            EXPECT_TRUE(i.to.starts_with("shared/")) << i.from << " includes " << i.to;
        }
}

TEST(IncludeGraph, TheCoordinatorIncludesNothingOfTheWorker)
{
    for (const Include& i : includes())
        if (i.from.starts_with("coordinator/")) {
            EXPECT_FALSE(i.to.starts_with("worker/")) << i.from << " includes " << i.to;
        }
}

TEST(IncludeGraph, TheTransportKnowsOnlyUtil)
{
    for (const Include& i : includes())
        if (moduleOf(i.from) == "shared/transport") {
            EXPECT_TRUE(moduleOf(i.to) == "shared/transport" || moduleOf(i.to) == "shared/util") << i.from << " includes " << i.to;
        }
}

TEST(IncludeGraph, NoModulesIncludeEachOtherAroundALoop)
{
    std::map<std::string, std::map<std::string, Include>> edges;  // module -> module -> one include that makes the edge
    for (const Include& i : includes())
        if (moduleOf(i.from) != moduleOf(i.to)) edges[moduleOf(i.from)].emplace(moduleOf(i.to), i);
    // Depth-first search; a module met again while on the path closes a loop.
    std::map<std::string, int> state;  // 0 unseen, 1 on the path, 2 done
    std::vector<std::string> path;
    std::function<void(const std::string&)> visit = [&](const std::string& m) {
        state[m] = 1;
        path.push_back(m);
        for (const auto& [next, why] : edges[m]) {
            if (state[next] == 1) {
                std::string loop;
                for (auto it = std::find(path.begin(), path.end(), next); it != path.end(); ++it) loop += *it + " -> ";
                ADD_FAILURE() << "a loop: " << loop << next << " (" << why.from << " includes " << why.to << ")";
            } else if (state[next] == 0) {
                visit(next);
            }
        }
        path.pop_back();
        state[m] = 2;
    };
    for (const auto& [m, unused] : edges)
        if (state[m] == 0) visit(m);
}

}  // namespace
}  // namespace tessera
