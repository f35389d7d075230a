#pragma once
// The message of the exception of type Ex that f() throws; the test fails when it throws none.

#include <catch2/catch.hpp>

#include <string>

namespace slipsweep::test {

template <class Ex, class F>
std::string message_of(F&& f) {
  try {
    f();
  } catch (const Ex& e) {
    return e.what();
  }
  FAIL("no exception of the expected type");
  return "";
}

}  // namespace slipsweep::test
