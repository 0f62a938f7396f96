#pragma once
#include <CLI/CLI.hpp>

namespace tessera {

// `tessera study FILE.json`: runs a declarative study (study_file.h), resumably, and writes its
// results (study_results.h).
void addStudyCommand(CLI::App& app);

}  // namespace tessera
