// volk's implementation (Debian libvulkan-volk-dev ships it as a header-side source file),
// compiled once into vqm_gpu. It is plain C that also compiles as C++.
#include <volk.c>
