#include "src/core/atomic-file.h"

#include <doctest/doctest.h>

#include <unistd.h>

#include "helpers.h"
#include "src/core/error.h"

using namespace interp;

TEST_CASE("atomic-file: the target appears only on commit") {
    test::TempDir dir;
    const auto target = dir / "out.txt";
    {
        AtomicFile f(target.string());
        f.write("hello");
        CHECK_FALSE(test::fs::exists(target));
        f.commit();
    }
    CHECK(test::read_file(target) == "hello");
}

TEST_CASE("atomic-file: an abandoned write leaves the old file and no temporary") {
    test::TempDir dir;
    const auto target = dir / "out.txt";
    write_file_atomic(target.string(), "old");
    {
        AtomicFile f(target.string());
        f.write("new, but never committed");
    }
    CHECK(test::read_file(target) == "old");
    int entries = 0;
    for (const auto& e : test::fs::directory_iterator(dir.path())) entries += e.exists();
    CHECK(entries == 1);
}

TEST_CASE("atomic-file: a folder that does not exist is an error naming the path") {
    test::TempDir dir;
    const auto target = dir / "missing" / "out.txt";
    try {
        AtomicFile f(target.string());
        FAIL("expected an error");
    } catch (const Error& e) {
        CHECK(std::string(e.what()).find(target.string() + ": cannot create") == 0);
    }
}

TEST_CASE("atomic-file: a folder named with a trailing slash commits as that folder, and a killed run's temporary is removed") {
    test::TempDir dir;
    // A temporary whose process is gone (no pid reaches 999999999), and one of a live process (ours, as another run's).
    const auto dead = dir / ".report.tmp-999999999", live = dir / (".report.tmp-" + std::to_string(::getppid()));
    test::fs::create_directories(dead);
    test::fs::create_directories(live);
    test::write_file(dead / "frame.png", "x");
    {
        AtomicFolder folder((dir / "report").string() + "/");
        test::write_file(test::fs::path(folder.path()) / "index.html", "<p>");
        folder.commit();
    }
    CHECK(test::read_file(dir / "report" / "index.html") == "<p>");
    CHECK_FALSE(test::fs::exists(dead));
    CHECK(test::fs::exists(live));
}
