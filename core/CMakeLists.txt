wmfc_library(wmfc_core
  SOURCES
    artifacts.cpp config.cpp interrupt.cpp logging.cpp manifest.cpp parallel.cpp progress.cpp runtime.cpp tensor.cpp
    text.cpp
    video.cpp zip_archive.cpp
  PUBLIC_DEPS
    wmfc_torch ${OpenCV_LIBS} yaml-cpp spdlog::spdlog fmt::fmt nlohmann_json::nlohmann_json
    Threads::Threads
  PRIVATE_DEPS
    ${CMAKE_DL_LIBS} ZLIB::ZLIB)
