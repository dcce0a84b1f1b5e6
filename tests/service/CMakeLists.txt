# Tests of the service: geometry (hand-computed range/bearing, transforms, calibration files,
# follow points, fusion), the daemon's frame decoding, and the gRPC API against an in-process
# server and the real wingmand binary.
wingman_test(service_geometry_test SOURCES geometry_test.cc LIBS wingman_geometry)
wingman_test(service_server_test SOURCES server_test.cc
             LIBS wingman_daemon wingman_client wingman_sequence absl::strings)
