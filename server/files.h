/* files: whole-file reads and atomic writes for the data directory. */
#ifndef MESHD_SERVER_FILES_H
#define MESHD_SERVER_FILES_H

#include <cjson/cJSON.h>

/* The file's bytes, NUL-terminated (malloc'ed), or NULL. */
char *files_read(const char *path)
    __attribute__((warn_unused_result));

/* Write o as JSON to path through a temporary file and a rename, so a reader (or a
 * restart after a crash) sees the old record or the new one, never half of one.
 * 0, or -1 on failure. */
int files_write_json(const char *path, const cJSON *o)
    __attribute__((warn_unused_result));

#endif
