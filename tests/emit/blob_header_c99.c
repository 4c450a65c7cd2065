/* Compiles kernels/polyopt_blob.h, implementation included, as strict C99: the header promises
 * renderers a C99 header with no dependency beyond the C standard library. Built as an object
 * library with -std=c99 -pedantic -Werror; nothing calls it (the behaviour is tested from C++ in
 * tests/emit/blob_test.cpp). */
#define POLYOPT_BLOB_IMPLEMENTATION
#include "polyopt_blob.h"

/* A use of every entry point, so that the compiler checks the calls too. */
int polyopt_blob_c99_check(const void* data, size_t size);
int polyopt_blob_c99_check(const void* data, size_t size) {
  polyopt_blob blob;
  char message[POLYOPT_BLOB_MESSAGE_SIZE];
  double in[5] = {0, 0, 0, 0, 550}, out[4], transmittance;
  int passes = 0;
  if (polyopt_blob_read(data, size, &blob, message, sizeof message) != POLYOPT_BLOB_OK) return -1;
  passes = polyopt_blob_eval(&blob, in, out, &transmittance);
  if (blob.num_ghosts > 0 && blob.ghosts[0].intensity > 0)
    passes += polyopt_blob_eval(&blob.ghosts[0].system, in, out, &transmittance);
  (void)polyopt_blob_poly_eval(&blob.main[0], blob.num_vars, in);
  (void)polyopt_blob_fnv1a64(data, size);
  polyopt_blob_free(&blob);
  return passes;
}
