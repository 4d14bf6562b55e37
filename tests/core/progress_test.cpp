#include "src/core/progress.h"

#include <doctest/doctest.h>

using namespace interp;

TEST_CASE("progress: durations format as m:ss and h:mm:ss") {
    CHECK(format_duration(0) == "0:00");
    CHECK(format_duration(65) == "1:05");
    CHECK(format_duration(3600 * 12 + 30 * 60) == "12:30:00");
    CHECK(format_duration(-1) == "?");
}
