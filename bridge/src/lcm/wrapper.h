/* The liblcm 1.3.1 API (Debian liblcm-dev) that bridge/build.rs runs bindgen over. */
#include <lcm/lcm.h>
#include <lcm/eventlog.h>
