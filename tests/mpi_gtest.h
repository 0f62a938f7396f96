#pragma once
// Running GoogleTest in every rank of an mpirun: only rank 0 prints gtest's report, every
// rank's failures still fail the job (mpirun exits non-zero when any rank does).

#include <cstdio>

#include <gtest/gtest.h>

namespace tessera {

inline int runTestsOfRank(int mpi_rank)
{
    if (mpi_rank != 0) {
        auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
        delete listeners.Release(listeners.default_result_printer());
    }
    int result = RUN_ALL_TESTS();
    if (result != 0) std::fprintf(stderr, "MPI rank %d: tests failed\n", mpi_rank);
    return result;
}

}  // namespace tessera
