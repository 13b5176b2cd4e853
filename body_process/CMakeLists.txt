# The body's processor: its part of the behaviour network, over DDS.
hannibal_add_executable(body_process SOURCES main.cpp
  DEPS hannibal::controller hannibal::cluster spdlog::spdlog)
