#include "files.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

char *files_read_bytes(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    char *data = NULL;
    size_t len = 0;
    FILE *mem = open_memstream(&data, &len);
    if (!mem) {
        fclose(f);
        return NULL;
    }
    char buf[8192];
    size_t got;
    while ((got = fread(buf, 1, sizeof buf, f)) > 0) fwrite(buf, 1, got, mem);
    int bad = ferror(f);
    fclose(f);
    if (fclose(mem) || bad) {
        free(data);
        return NULL;
    }
    if (size) *size = len;
    return data;
}

char *files_read(const char *path)
{
    return files_read_bytes(path, NULL);
}

/* fsync the directory holding path, so a rename in it is durable */
static int sync_dir_of(const char *path)
{
    const char *slash = strrchr(path, '/');
    char dir[1400];
    int len = !slash ? 0 : slash == path ? 1 : (int)(slash - path);
    if (len) snprintf(dir, sizeof dir, "%.*s", len, path);
    else snprintf(dir, sizeof dir, ".");
    int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) return -1;
    int bad = fsync(fd);
    close(fd);
    return bad;
}

int files_write_atomic(const char *path, int (*write_body)(FILE *f, const void *arg),
                       const void *arg)
{
    char tmp[1400];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    FILE *f = fopen(tmp, "wbe");
    if (!f) return -1;
    int bad = write_body(f, arg) || fflush(f) || fsync(fileno(f));
    int err = bad ? errno : 0;
    if (fclose(f) && !bad) bad = 1, err = errno;
    if (!bad && rename(tmp, path)) bad = 1, err = errno;
    if (!bad && sync_dir_of(path)) bad = 1, err = errno, unlink(path);
    if (bad) {
        unlink(tmp);
        errno = err ? err : EIO;
        return -1;
    }
    return 0;
}

static int write_text(FILE *f, const void *text)
{
    return fputs(text, f) < 0 ? -1 : 0;
}

int files_write_json(const char *path, const cJSON *o)
{
    char *text = cJSON_PrintUnformatted(o);
    if (!text) {
        errno = ENOMEM;
        return -1;
    }
    int r = files_write_atomic(path, write_text, text);
    int err = errno;
    cJSON_free(text);
    errno = err;
    return r;
}
