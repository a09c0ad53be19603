// Helper for the GL fixture's self-test: proves that #include works.
float vstk_test_offset() { return 1.5; }
