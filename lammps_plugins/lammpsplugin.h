/* -*- c++ -*- ----------------------------------------------------------
   The LAMMPS plugin ABI (docs.lammps.org, Developer_plugins). The PyPI wheel does not
   ship lammpsplugin.h (its include folder lacks it), so it is declared here with the same layout.
------------------------------------------------------------------------- */
#ifndef TRIBODEM_LAMMPSPLUGIN_H
#define TRIBODEM_LAMMPSPLUGIN_H

extern "C" {
typedef void *(lammpsplugin_factory1)(void *);
typedef void *(lammpsplugin_factory2)(void *, int, char **);

typedef struct {
  const char *version;
  const char *style;
  const char *name;
  const char *info;
  const char *author;
  union {
    lammpsplugin_factory1 *v1;
    lammpsplugin_factory2 *v2;
  } creator;
  void *handle;
} lammpsplugin_t;

typedef void (*lammpsplugin_regfunc)(lammpsplugin_t *, void *);
void lammpsplugin_init(void *, void *, void *);
}

#endif
