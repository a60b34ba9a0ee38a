/* files: whole-file reads and durable atomic writes for the data directory. */
#ifndef MESHD_SERVER_FILES_H
#define MESHD_SERVER_FILES_H

#include <stdio.h>

#include <cjson/cJSON.h>

/* The file's bytes, NUL-terminated (malloc'ed), or NULL. */
char *files_read(const char *path)
    __attribute__((warn_unused_result));
/* The same, with their count in *size (the bytes may hold NULs). */
char *files_read_bytes(const char *path, size_t *size)
    __attribute__((warn_unused_result));

/* Write path through a temporary file that write_body fills (0, or -1 on a failed
 * write), fsync'ed, renamed over path, and the directory fsync'ed: a reader or a restart
 * sees the old file or the new one, never half of one, and once this returns 0 the new
 * one survives a power loss. 0, or -1 with errno saying why (ENOSPC: the disk is full);
 * on failure nothing is left behind. */
int files_write_atomic(const char *path, int (*write_body)(FILE *f, const void *arg),
                       const void *arg)
    __attribute__((warn_unused_result));

/* files_write_atomic of o as JSON. */
int files_write_json(const char *path, const cJSON *o)
    __attribute__((warn_unused_result));

#endif
