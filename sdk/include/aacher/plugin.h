/* AACHER plugin ABI: entry point, factory, descriptors, settings, host table.
 *
 * Pure C99. Nothing here allocates across the boundary: every pointer a plugin returns stays owned by the
 * plugin and valid for the lifetime stated next to it. Every public name starts with `aacher_` / `AACHER_`.
 *
 * Threading classes: every function pointer and field in these headers carries one.
 *   [thread-safe]  a function: may be called from any thread, concurrently. A field: fixed before the struct
 *                  is handed over and never changed while it is valid, so any thread may read it.
 *   [main-thread]  called by the host from the thread that loaded the library, never concurrently.
 *   [instance]     a function: one instance is never called concurrently, but successive calls may come from
 *                  different threads; different instances may be used concurrently. A field: read and written
 *                  only under that rule, by the instance's calls or by the caller of the one call it belongs to.
 *   [collective]   a host collective (agent.h): every worker makes the same calls in the same order with the
 *                  same sizes; within a process one call at a time, from any thread.
 *   [beside-train] an agent extension's function (agent.h, the policy snapshot): may run on a thread of its
 *                  own while the same instance runs train() or update_targets(), and only those; otherwise as
 *                  [instance].
 */
#ifndef AACHER_PLUGIN_H
#define AACHER_PLUGIN_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ABI version. A library whose major differs from the host's is refused; minor is additive only
 * (new interface ids, new extensions), so a host accepts any minor. */
#define AACHER_ABI_MAJOR 1
#define AACHER_ABI_MINOR 2
#define AACHER_ABI_PATCH 0

#if defined(_WIN32)
#define AACHER_EXPORT __declspec(dllexport)
#else
#define AACHER_EXPORT __attribute__((visibility("default")))
#endif

typedef struct aacher_version {
  uint32_t major; /* [thread-safe] incompatible changes */
  uint32_t minor; /* [thread-safe] additions only (interface ids, extensions) */
  uint32_t patch; /* [thread-safe] fixes, no change to the contract */
} aacher_version;

/* 1 when a library built against ABI `v` can be used by code built against this header (the majors match: a
 * minor version only adds interface ids and extensions, which are looked up by id), else 0. The host refuses a
 * library for which this is 0; a plugin may ask it of host->abi. */
static inline int32_t aacher_abi_compatible(aacher_version v) { return v.major == AACHER_ABI_MAJOR ? 1 : 0; }

/* Status codes returned by every fallible function. On anything but AACHER_OK the instance's
 * last_error() says what went wrong. */
typedef int32_t aacher_status;
#define AACHER_OK 0
#define AACHER_ERROR 1            /* generic failure */
#define AACHER_INVALID_ARGUMENT 2 /* a bad setting, shape, pointer or value */
#define AACHER_UNSUPPORTED 3      /* the call is valid but this plugin does not do it */
#define AACHER_IO_ERROR 4         /* a file or network operation failed */
#define AACHER_OUT_OF_MEMORY 5
#define AACHER_INTERNAL 6         /* a bug inside the plugin (e.g. an exception caught at the boundary) */

/* ------------------------------------------------------------------------------------------------ */
/* Settings: the schema a descriptor publishes, and the resolved values the host passes to create(). */

typedef int32_t aacher_param_type;
#define AACHER_PARAM_BOOL 0
#define AACHER_PARAM_INT 1
#define AACHER_PARAM_FLOAT 2  /* double precision */
#define AACHER_PARAM_STRING 3 /* free text, or one of `choices` when choice_count > 0 */
#define AACHER_PARAM_FLOAT_LIST 4

/* A typed value. Only the member matching `type` is meaningful; units are those of the parameter's doc. */
typedef struct aacher_value {
  aacher_param_type type;  /* [thread-safe] AACHER_PARAM_*: which member below holds the value */
  int32_t b;               /* [thread-safe] BOOL: 0 or 1 */
  int64_t i;               /* [thread-safe] INT */
  double f;                /* [thread-safe] FLOAT */
  const char *s;           /* [thread-safe] STRING: NUL-terminated, never NULL for a STRING value */
  const double *list;      /* [thread-safe] FLOAT_LIST: list_len values (may be NULL when list_len == 0) */
  uint32_t list_len;       /* [thread-safe] FLOAT_LIST: number of values */
} aacher_value;

/* One entry of a config schema. Ranges are inclusive and apply to INT, FLOAT and every FLOAT_LIST element;
 * has_min/has_max say whether a bound exists. */
typedef struct aacher_param {
  const char *key;            /* [thread-safe] snake_case, unique within the descriptor; never "id" or "plugin" */
  aacher_param_type type;     /* [thread-safe] AACHER_PARAM_* */
  aacher_value default_value; /* [thread-safe] must itself satisfy the range/choices; default_value.type == type */
  int32_t has_min;            /* [thread-safe] 1 when `min` bounds the value, else 0 */
  int32_t has_max;            /* [thread-safe] 1 when `max` bounds the value, else 0 */
  double min;                 /* [thread-safe] the inclusive lower bound, in the parameter's unit */
  double max;                 /* [thread-safe] the inclusive upper bound, in the parameter's unit */
  const char *const *choices; /* [thread-safe] STRING only: choice_count allowed values, or NULL (free text) */
  uint32_t choice_count;      /* [thread-safe] number of `choices`, 0 for none */
  const char *doc;            /* [thread-safe] one line: what it does (each choice's effect), with its unit */
} aacher_param;

/* The resolved settings given to create(): exactly one entry per schema key, in schema order, each already
 * checked against the schema by the host (type, range, choices), defaults filled in. Valid only during the
 * create() call: a plugin copies what it keeps. */
typedef struct aacher_setting {
  const char *key;    /* [instance] the schema key (valid during create()) */
  aacher_value value; /* [instance] its value, of the schema's type */
} aacher_setting;

typedef struct aacher_settings {
  uint32_t count;              /* [instance] number of items: the descriptor's param_count */
  const aacher_setting *items; /* [instance] count settings, in schema order */
} aacher_settings;

/* ------------------------------------------------------------------------------------------------ */
/* Descriptors: what a factory can create, readable without creating anything. */

#define AACHER_KIND_ENV "env"
#define AACHER_KIND_AGENT "agent"

/* The instance tables of this ABI version (declared in env.h and agent.h). */
#define AACHER_ENV_INTERFACE "aacher.env/1"
#define AACHER_AGENT_INTERFACE "aacher.agent/1"

/* The interface a host of this ABI version drives for a descriptor kind: AACHER_ENV_INTERFACE for
 * AACHER_KIND_ENV, AACHER_AGENT_INTERFACE for AACHER_KIND_AGENT, NULL for any other kind (or NULL). The host
 * creates only descriptors whose interface_id is the one of their kind, and skips the others with a warning
 * naming the library and the id, so what create() returns is always the table the host takes it for. */
static inline const char *aacher_kind_interface(const char *kind) {
  if (kind && strcmp(kind, AACHER_KIND_ENV) == 0) return AACHER_ENV_INTERFACE;
  if (kind && strcmp(kind, AACHER_KIND_AGENT) == 0) return AACHER_AGENT_INTERFACE;
  return NULL;
}

/* Descriptor flags. */
#define AACHER_FLAG_NONDETERMINISTIC 0x1u /* reset(seed) does not reproduce episodes (e.g. real hardware) */

/* Every field, and everything it points to, stays valid and unchanged until deinit(). */
typedef struct aacher_descriptor {
  const char *id;             /* [thread-safe] unique among all loaded plugins, e.g. "FetchPush", "aacher" */
  const char *kind;           /* [thread-safe] AACHER_KIND_ENV or AACHER_KIND_AGENT */
  const char *interface_id;   /* [thread-safe] the instance table create() returns: aacher_kind_interface(kind) */
  const char *version;        /* [thread-safe] the plugin's own version, "MAJOR.MINOR.PATCH" */
  const char *description;    /* [thread-safe] one line: what it is */
  const aacher_param *params; /* [thread-safe] the settings schema: param_count entries, NULL when there are none */
  uint32_t param_count;       /* [thread-safe] number of entries in `params` */
  uint32_t flags;             /* [thread-safe] AACHER_FLAG_* bits, 0 for none */
} aacher_descriptor;

/* ------------------------------------------------------------------------------------------------ */
/* The host table, given to init() and to create(); valid until deinit() returns. A plugin loaded without a host
 * (a test, a tool) gets NULL in its place: it must work as with a host that drops its log lines and offers no
 * extension. The `aacher` host always passes its table, with both functions set. */

typedef int32_t aacher_log_level;
#define AACHER_LOG_DEBUG 0
#define AACHER_LOG_INFO 1
#define AACHER_LOG_WARN 2
#define AACHER_LOG_ERROR 3

typedef struct aacher_host {
  aacher_version abi;   /* [thread-safe] the host's ABI version */
  const char *name;     /* [thread-safe] e.g. "aacher 0.1.0" */
  void *host_data;      /* [thread-safe] opaque, for the host; a plugin never touches it */
  /* [thread-safe] Writes one log line attributed to `source` (a descriptor id or library name). */
  void (*log)(const struct aacher_host *host, aacher_log_level level, const char *source, const char *message);
  /* [thread-safe] A host extension by id (e.g. AACHER_COLLECTIVE_EXTENSION), or NULL when the host has none. */
  const void *(*get_extension)(const struct aacher_host *host, const char *extension_id);
} aacher_host;

/* ------------------------------------------------------------------------------------------------ */
/* Factory and entry point. */

#define AACHER_FACTORY_ID "aacher.factory/1"

typedef struct aacher_factory {
  /* [thread-safe] Number of descriptors. */
  uint32_t (*count)(const struct aacher_factory *factory);
  /* [thread-safe] Descriptor `index` (0 <= index < count), or NULL. Valid until deinit(). */
  const aacher_descriptor *(*get_descriptor)(const struct aacher_factory *factory, uint32_t index);
  /* [thread-safe] Creates an instance of descriptor `id` with `settings` (host: the host table, or NULL as
   * above). Returns the instance table named by the descriptor's interface_id (e.g. aacher_env*), or NULL on
   * failure, in which case a NUL-terminated message is written to `error` (at most error_len bytes,
   * truncated). Destroy it with its destroy(). */
  void *(*create)(const struct aacher_factory *factory, const aacher_host *host, const char *id,
                  const aacher_settings *settings, char *error, size_t error_len);
} aacher_factory;

/* The one exported symbol of a plugin library: `const aacher_entry aacher_plugin_entry`. */
#define AACHER_ENTRY_SYMBOL "aacher_plugin_entry"

typedef struct aacher_entry {
  aacher_version abi;  /* [thread-safe] the ABI the library was built against: {AACHER_ABI_MAJOR, MINOR, PATCH} */
  /* [main-thread] Called once after loading, before anything else, with the host table (or NULL: no host, as
   * above). Returns 1 on success, 0 on failure (the library is then not used and deinit is not called). */
  int32_t (*init)(const aacher_host *host);
  /* [main-thread] Called once before the host stops using the library; every instance is destroyed. */
  void (*deinit)(void);
  /* [thread-safe] The factory with id `factory_id` (AACHER_FACTORY_ID), or NULL. */
  const aacher_factory *(*get_factory)(const char *factory_id);
} aacher_entry;

#ifdef __cplusplus
}
#endif

#endif /* AACHER_PLUGIN_H */
