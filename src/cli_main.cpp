// Temporary demo entry point until the sweep CLI lands.
#include <cstdio>
#include "slipsweep/engine.hpp"
int main() {
  slipsweep::ModelParams p;
  const auto r = slipsweep::simulate(p, {});
  std::printf("outcome %d reason %d period %d strides %u apex %.12f speed %.12f steps %llu\n",
              int(r.outcome), int(r.reason), int(r.period), r.strides, r.apex_height, r.apex_speed,
              (unsigned long long)r.steps);
}
