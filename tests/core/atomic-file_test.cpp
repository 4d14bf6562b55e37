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
    char host[256] = {};
    ::gethostname(host, sizeof host - 1);
    const std::string prefix = ".report.tmp-" + std::string(host) + "-";
    const auto dead = dir / (prefix + "999999999"), dead_old = dir / (prefix + "999999998.old"),
               live = dir / (prefix + std::to_string(::getppid())), other_host = dir / ".report.tmp-elsewhere-999999999";
    for (const auto& p : {dead, dead_old, live, other_host}) test::fs::create_directories(p);
    test::write_file(dead / "frame.png", "x");
    // While the target is missing nothing is removed: a run killed between the two renames of
    // commit() leaves the only copies there.
    { AtomicFolder untouched((dir / "report").string()); }
    CHECK(test::fs::exists(dead));
    test::fs::create_directories(dir / "report");
    {
        AtomicFolder folder((dir / "report").string() + "/");
        test::write_file(test::fs::path(folder.path()) / "index.html", "<p>");
        folder.commit();
    }
    CHECK(test::read_file(dir / "report" / "index.html") == "<p>");
    CHECK_FALSE(test::fs::exists(dead));
    CHECK_FALSE(test::fs::exists(dead_old));
    CHECK(test::fs::exists(live));
    CHECK(test::fs::exists(other_host));  // another host's process: this one cannot tell it is gone

    // The current folder, or one above it, is never the target: replacing it would delete it.
    const auto cwd = test::fs::current_path();
    test::fs::current_path(dir / "report");
    for (const std::string& t : {std::string("."), std::string(".."), std::string("./"), (dir / "report").string(), std::string("/")}) {
        CAPTURE(t);
        CHECK(test::error_of([&] { AtomicFolder f(t); }).find("is the current folder or one above it") != std::string::npos);
    }
    test::fs::current_path(cwd);
    CHECK(test::read_file(dir / "report" / "index.html") == "<p>");
}
