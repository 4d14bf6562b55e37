#include "src/core/progress.h"

#include <doctest/doctest.h>

using namespace interp;

TEST_CASE("progress: durations format as m:ss and h:mm:ss") {
    CHECK(format_duration(0) == "0:00");
    CHECK(format_duration(65) == "1:05");
    CHECK(format_duration(3600 * 12 + 30 * 60) == "12:30:00");
    CHECK(format_duration(-1) == "?");
}

TEST_CASE("progress: units of steps count their steps where they run and the rest when they arrive") {
    UnitProgress p("test", 3, 10, "episodes", true);
    for (int i = 0; i < 4; ++i) p.step(0);
    CHECK(p.steps_counted() == 4);
    p.done(0);  // ended early, after 4 of its 10 steps
    CHECK(p.steps_counted() == 10);
    for (int i = 0; i < 12; ++i) p.step(1);  // never more than a unit's steps
    CHECK(p.steps_counted() == 20);
    p.done(1);
    CHECK(p.steps_counted() == 20);
    p.done(2);  // run elsewhere: all of its steps at once
    CHECK(p.steps_counted() == 30);
    p.done(2);
    p.step(2);
    p.step(7);  // not a unit of this job
    CHECK(p.steps_counted() == 30);
}

TEST_CASE("progress: a unit's steps counted several at a time stop at its budget") {
    UnitProgress p("test", 2, 10, "controllers", true);
    p.step(0, 4);
    p.step(0, 0);
    CHECK(p.steps_counted() == 4);
    p.step(0, 8);  // 12 asked, 6 left in the unit
    CHECK(p.steps_counted() == 10);
    p.step(1, 3);
    p.done(1);
    p.step(1, 5);  // after done: nothing more
    CHECK(p.steps_counted() == 20);
}
