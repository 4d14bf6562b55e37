// Finite-difference gradient checks for the policy tests, in double precision: an analytic
// gradient g_i is accepted when |g_i - n_i| <= kAbsTol + kRelTol * max(|g_i|, |n_i|), n_i the
// central difference (L(x + h e_i) - L(x - h e_i)) / 2h with h = 1e-5.
//
// Why these numbers: in double precision the central difference is off by about h^2/6 * L'''
// (~1e-11 for the O(1) third derivatives of these tiny networks) plus rounding of about
// 1e-16 * |L| / h (~1e-10 for |L| ~ 1-10), so a correct gradient agrees to ~1e-10 absolute and
// ~1e-8 relative (measured over every check here: worst absolute error 3e-9, worst relative error
// 1.4e-8 among entries above 0.01, worst error / allowance 0.09 even with a 1e-9 floor); a wrong
// one (a missing term, a transposed product, a sign, a 1% slip in one term) is off by 1e-3
// relative or more. 1e-6 relative and 1e-8 absolute sit between the two with a margin of ten or
// more on either side.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace test {

constexpr double kRelTol = 1e-6, kAbsTol = 1e-8, kStep = 1e-5;

// Checks analytic[i] against the central difference of `loss` in x[i], for each i in `indices`
// (every entry when empty). x is restored afterwards. Fails the current doctest case on a
// mismatch (naming `what` and the index), and also when every numeric gradient is zero, which
// would mean the loss does not depend on x at all.
void check_gradient(const std::string& what, std::vector<double>& x, const std::vector<double>& analytic,
                    const std::function<double()>& loss, std::vector<int64_t> indices = {});

// Normal(0, std) values from a seed.
std::vector<double> random_values(int64_t n, uint64_t seed, double std = 1.0);

}  // namespace test
