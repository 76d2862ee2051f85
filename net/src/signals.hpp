// SIGTERM / SIGINT as a DDS guard condition: the signals are blocked in every thread (call
// before creating the participant, whose threads inherit the mask) and a thread sigwait()s for
// them, sets a flag and triggers the guard condition, so that a wait wakes at once.
#pragma once

#include <dds/dds.h>

namespace fmpc::net::detail {

//! Blocks SIGTERM and SIGINT and starts the waiting thread (once per process).
void install_stop_handler();
//! The guard condition to trigger on a stop request (0: none).
void set_stop_guard(dds_entity_t guard);
bool stop_requested();

}  // namespace fmpc::net::detail
