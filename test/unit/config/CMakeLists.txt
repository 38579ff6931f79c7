# Unit tests of the strict config reader and the scenario sections.
pmilc_add_gtest(test_config SOURCES test_config.cpp LIBS pmilc::config)
