// SIGINT/SIGTERM → a flag that long loops poll, so they can finish the current step and save.
#pragma once

namespace wmfc {

// Installs handlers for SIGINT and SIGTERM (idempotent). A second signal exits immediately.
void install_stop_signals();
bool stop_signal_received();
// For tests and for callers that want to stop a loop programmatically.
void raise_stop_signal();
void clear_stop_signal();

}  // namespace wmfc
