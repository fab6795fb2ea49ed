// Compiles tests/support/test_pch.hpp into the precompiled header the test executables reuse
// (tests/CMakeLists.txt); the program itself does nothing.
int main() { return 0; }
