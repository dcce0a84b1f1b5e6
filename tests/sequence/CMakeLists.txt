# Tests of sequence/: the OTB layout reader and writer, and the synthetic generator.
wingman_test(sequence_test SOURCES sequence_test.cc LIBS wingman_sequence GTest::gmock)
wingman_test(synthetic_test SOURCES synthetic_test.cc LIBS wingman_sequence GTest::gmock)
