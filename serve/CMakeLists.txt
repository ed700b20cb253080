# The HTTP front of the live detector (`wmfc serve`): routes, admission and counters
# (live_server.cpp) over connections with deadlines and a bounded queue (connection.cpp).
wmfc_library(wmfc_serve
  SOURCES connection.cpp live_server.cpp
  PUBLIC_DEPS wmfc_core wmfc_pipeline
  PRIVATE_DEPS PkgConfig::HTTPLIB)
