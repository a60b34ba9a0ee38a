#include "files.h"

#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

char *files_read(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    char *text = NULL;
    size_t len = 0;
    FILE *mem = open_memstream(&text, &len);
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
        free(text);
        return NULL;
    }
    return text;
}

int files_write_json(const char *path, const cJSON *o)
{
    char *text = cJSON_PrintUnformatted(o);
    if (!text) return -1;
    char tmp[1400];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    FILE *f = fopen(tmp, "w");
    int bad = !f || fputs(text, f) < 0;
    if (f) bad |= fclose(f) != 0;
    cJSON_free(text);
    if (bad || rename(tmp, path)) {
        unlink(tmp);
        return -1;
    }
    return 0;
}
