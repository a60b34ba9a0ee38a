/* The one place the version lives. */
#ifndef MESHD_VERSION_H
#define MESHD_VERSION_H
#define MESHD_VERSION "0.1.0"
#endif
