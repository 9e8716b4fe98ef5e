#pragma once
// A minimal C-style haptic SDK surface: the handful of calls every vendor SDK
// (OpenHaptics HD, Force Dimension DHD, CHAI3D's cGenericHapticDevice) offers
// in some form. SdkDevice (sdk_device.hpp) is written against this surface
// only; supporting a real device means implementing these six functions on
// top of the vendor's library (see docs/operator_station.md, "Plugging in a
// real device"). The implementation shipped here finds no device: it lets
// the adapter compile, link and be tested for its error path without an SDK.
//
// Units: metres, newtons, seconds, the vendor's device frame.

#include <cstdint>

extern "C" {

struct tm_sdk_device;  // opaque vendor handle

struct tm_sdk_info {
  char model[64];
  double max_force_n;
  double workspace_m[3];
};

// 0 = success, negative = vendor error code (tm_sdk_error_string explains).
int tm_sdk_open(const char* name, tm_sdk_device** out);
int tm_sdk_info_get(tm_sdk_device* dev, tm_sdk_info* info);
// Latest servo-thread sample: position (m), velocity (m/s), device clock (s).
int tm_sdk_get_state(tm_sdk_device* dev, double pos_m[3], double vel_m_s[3], double* t_s);
// Force applied until the next call (zero-order hold in the vendor's servo loop).
int tm_sdk_set_force(tm_sdk_device* dev, const double f_n[3]);
void tm_sdk_close(tm_sdk_device* dev);
const char* tm_sdk_error_string(int code);
}
