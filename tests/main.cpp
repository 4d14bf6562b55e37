// The test runner: doctest's own, plus two rules that CTest's one-entry-per-test-case runs rely on.
//  - A run in which no test case passed the filters fails (exit 1). CTest runs each case as
//    `interp_tests --test-case=NAME`; a name that doctest_discover_tests escaped wrongly (commas,
//    before doctest 2.4.9) or a filter that matches nothing would otherwise pass having run nothing.
//  - A run whose every test case called test::skip (a missing tool or CPU feature) and failed
//    nothing exits with test::kSkipExitCode, which tests/CMakeLists.txt gives CTest as
//    SKIP_RETURN_CODE: such an entry shows as skipped, not passed.
// Queries (--help, --list-test-cases, ...) run no test and keep doctest's exit status.
#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest/doctest.h>

#include <cstdio>

#include "helpers.h"

namespace {

struct RunCount {
    bool run_ended = false;     // test_run_end was reported: this was a test run, not a query
    int started = 0;            // test cases that passed the filters and ran
    int skipped = 0;            // of those, cases that called test::skip
    bool current_skipped = false;
};
RunCount count;

// A listener (not a reporter): it sees the run next to the console reporter and prints nothing.
struct RunCounter : doctest::IReporter {
    explicit RunCounter(const doctest::ContextOptions&) {}
    void report_query(const doctest::QueryData&) override {}
    void test_run_start() override {}
    void test_run_end(const doctest::TestRunStats&) override { count.run_ended = true; }
    void test_case_start(const doctest::TestCaseData&) override {
        ++count.started;
        count.current_skipped = false;
    }
    void test_case_reenter(const doctest::TestCaseData&) override {}
    void test_case_end(const doctest::CurrentTestCaseStats&) override {
        if (count.current_skipped) ++count.skipped;
        count.current_skipped = false;
    }
    void test_case_exception(const doctest::TestCaseException&) override {}
    void subcase_start(const doctest::SubcaseSignature&) override {}
    void subcase_end() override {}
    void log_assert(const doctest::AssertData&) override {}
    void log_message(const doctest::MessageData&) override {}
    void test_case_skipped(const doctest::TestCaseData&) override {}
};

}  // namespace

REGISTER_LISTENER("interp_run_count", 1, RunCounter);

namespace test {

void skip(const std::string& reason, std::source_location where) {
    ADD_MESSAGE_AT(where.file_name(), static_cast<int>(where.line()), "skipped: " << reason);
    count.current_skipped = true;
}

}  // namespace test

int main(int argc, char** argv) {
    doctest::Context context(argc, argv);
    const int status = context.run();
    if (!count.run_ended || status != 0) return status;
    if (count.started == 0) {
        std::fprintf(stderr, "interp_tests: no test case passed the filters, so nothing was tested\n");
        return 1;
    }
    if (count.skipped == count.started) return test::kSkipExitCode;
    return 0;
}
