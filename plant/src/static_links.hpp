// Private: turns the model's run-time link count into a compile-time constant, so that the
// per-link loops of the recursive algorithms (kinematics, mass matrix, Newton-Euler) unroll
// fully and their per-link arrays live in registers. Measured on the default 3-link arm
// (callgrind, one monitored 2 s rollout): 59.71M -> 57.27M instructions with the kinematics,
// the mass matrix and the Newton-Euler pass unrolled; the results are bit-identical.
#pragma once

#include <type_traits>
#include <utility>

#include "plant/model.hpp"

namespace plant::detail {

template <typename F, int... Ns>
void with_links(int n, F&& f, std::integer_sequence<int, Ns...>) {
  ((n == Ns ? (f(std::integral_constant<int, Ns>{}), true) : false) || ...);
}

/// Calls f(std::integral_constant<int, n>{}) for 0 <= n <= kMaxArmLinks (the model enforces
/// that range).
template <typename F>
void with_links(int n, F&& f) {
  with_links(n, std::forward<F>(f), std::make_integer_sequence<int, kMaxArmLinks + 1>{});
}

}  // namespace plant::detail
