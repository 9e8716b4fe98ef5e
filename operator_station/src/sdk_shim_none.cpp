// The shim implementation used when no vendor SDK is built in: every open
// fails with a clear message. A real port replaces this file with one that
// forwards to the vendor library (docs/operator_station.md).
#include "telemill/operator_station/sdk_shim.hpp"

extern "C" {

int tm_sdk_open(const char*, tm_sdk_device** out) {
  if (out != nullptr) *out = nullptr;
  return -1;
}
int tm_sdk_info_get(tm_sdk_device*, tm_sdk_info*) {
  return -2;
}
int tm_sdk_get_state(tm_sdk_device*, double*, double*, double*) {
  return -2;
}
int tm_sdk_set_force(tm_sdk_device*, const double*) {
  return -2;
}
void tm_sdk_close(tm_sdk_device*) {}
const char* tm_sdk_error_string(int code) {
  switch (code) {
    case -1: return "no haptic SDK is built in (this build uses the placeholder shim); see docs/operator_station.md";
    case -2: return "device not open";
    default: return "unknown SDK error";
  }
}
}
