#pragma once
// `tessera bench exchange`: the frame exchange alone, through shared memory (forked worker
// processes) or MPI (the ranks of an mpirun), on a wall whose regions reach into their
// neighbours' tiles by a given share.

#include <CLI/CLI.hpp>

namespace tessera {

void addBenchExchangeCommand(CLI::App& bench);

}  // namespace tessera
