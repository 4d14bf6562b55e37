// mpirun -n 2 interp index build: the token tables computed in blocks across two ranks, the graph
// on rank 0, and the files the same bytes as one process writes (at --threads 1, where the graph
// is reproducible); a bad input is one error line, printed once.

#include <doctest/doctest.h>

#include "cli/index-files.h"
#include "helpers.h"

namespace {

// Lines of stderr that interp wrote (mpirun adds banners of its own).
}  // namespace

TEST_CASE("mpirun -n 2 index build writes the one-process index byte for byte") {
    if (!test::mpi_available()) return test::skip("this build has no MPI (libopenmpi-dev and openmpi-bin)");
    test::TempDir dir;
    // 6144 rows (posting lists in two blocks), 1500 tokens (token tables in three blocks)
    test::synth(dir / "m", {.layers = 3, .d_model = 64, .d_ff = 2048, .vocab = 1500, .plants = {}, .quiet = true});
    const std::string model = test::quote((dir / "m").string());
    REQUIRE(test::run_interp("project " + model + " --quiet --out " + test::quote((dir / "c").string())).status == 0);
    auto args = [&](const std::string& cache) {
        return "index build --cache " + test::quote(cache) + " --model " + model + " --sketch-dim 32 --threads 1";
    };

    const std::string alone = test::cache_copy(dir / "c", "alone"), ranks = test::cache_copy(dir / "c", "ranks");
    auto r = test::run_interp(args(alone));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    r = test::run_interp_mpi(2, args(ranks));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("index of 6144 neurons") != std::string::npos);
    CHECK(r.out.find("index of", r.out.find("index of") + 1) == std::string::npos);  // said by rank 0 only
    const test::IndexFiles one = test::index_files(alone), two = test::index_files(ranks);
    CHECK(one.graph == two.graph);
    CHECK(one.tokens == two.tokens);
    CHECK(one.meta == two.meta);
}

TEST_CASE("mpirun -n 2 index build of a missing cache: exit status 1 and one error line") {
    if (!test::mpi_available()) return test::skip("this build has no MPI (libopenmpi-dev and openmpi-bin)");
    test::TempDir dir;
    test::synth(dir / "m", test::small_params());
    const auto r = test::run_interp_mpi(2, "index build --cache " + test::quote((dir / "missing").string()) + " --model " +
                                               test::quote((dir / "m").string()) + " --threads 1");
    CHECK(r.status == 1);
    CHECK(test::interp_lines(r.err) == 1);
    CHECK(r.err.find("missing: cannot open") != std::string::npos);
}
