// SPDX-License-Identifier: MIT
// havd configuration: defaults, INI file (libinih), environment and command-line overrides.
#ifndef HAV_CONFIG_H
#define HAV_CONFIG_H

#include <stddef.h>

#include <havtune/ids.h>

/** When the daemon's own device runs on its simulation. */
enum hav_sim_mode { HAV_SIM_AUTO = 0, HAV_SIM_OFF = 1, HAV_SIM_FORCE = 2 };

/** Every setting (the key table in config.c, man/havd.conf.5; "R" = reloaded on SIGHUP). */
typedef struct hav_config {
	/* [daemon] */
	char device_id[64];      /**< id of the daemon's own (simulated) device */
	char state_dir[256];     /**< dose journal directory */
	char runtime_dir[256];   /**< producer socket directory */
	int log_level;           /**< R: enum hav_log_level */
	int sim;                 /**< enum hav_sim_mode */
	/* [dds] */
	int dds_domain;          /**< 0..232, or -1 for CycloneDDS's default */
	char topic_prefix[HAV_TOPIC_PREFIX_MAX + 1]; /**< prefix of every topic name (havtune/ids.h) */
	/* [rt] */
	int rt_priority;         /**< SCHED_FIFO priority 1..99; 0 = do not ask for it */
	double rt_period_ms;     /**< RT loop period, ms, 0.2..20 */
	int rt_cpu;              /**< CPU to pin the RT thread to, or -1 */
	int lock_memory;         /**< mlockall when permitted */
	/* [pipeline] */
	double span_s;           /**< processing block, s, 0.01..1 */
	/* [ingest] */
	unsigned max_producers;  /**< 1..64 */
	unsigned socket_mode;    /**< octal file mode of producer.sock */
	/* [dose] */
	double flush_interval_s; /**< R: journal fsync interval, s, 0.05..1 */
	int rollover_min;        /**< R: day rollover, minutes after local midnight, 0..1439 */
	/* [sim] */
	double sim_fs_hz;        /**< simulated sample rate, Hz, 1000..50000 */
	double sim_amplitude;    /**< R: simulated handle acceleration peak, m/s^2, 0..1000 */
	double sim_f_op_hz;      /**< R: simulated percussion frequency, Hz, 5..200 (built-in) */
	int sim_twin;            /**< 1: the digital twin (dsp/twin.h); 0: the built-in source */
	char sim_scenario[256];  /**< scenario name or file of the twin (drill + nominal plant);
				  *   "" = the built-in default (hav_scenario_default) */
	double sim_perturb;      /**< spread of the twin's true parameters around the nominal
				  *   ones the tuner is given, 0..0.5 */
	unsigned long long sim_seed; /**< seed of that perturbation (which "true" absorber) */
	/* [absorber] */
	char mode[16];           /**< initial mode: off | passive | adaptive | manual */
	double pressure_pa;      /**< passive (and initial manual) pressure, Pa, 0..1e7 (the
				  *   tuner clamps it to the actuator's limits) */
	char plant[256];         /**< scenario name or file whose [plant]/[actuator] are the
				  *   nominal absorber of stream devices; "" = the sim's */
	double detune;           /**< tuner target f_I / f_op: 0 = least |T(f_op)|, or 0.8..1.1 */
	double save_interval_s;  /**< R: tuner state written at most this often, s, 1..3600 */
	/* [operators] */
	int trigger;             /**< R: enum hav_trigger: when a tool counts as running */
	double trigger_floor;    /**< R: level trigger: a span's weighted a_hv floor, m/s^2 */
	char declared[256];      /**< R: "DEVICE=AHV, ..." declared emissions, m/s^2 ("" none) */
	char models[256];        /**< R: "DEVICE=MODEL, ..." the tools' models ("" none) */
	/* [status] */
	double status_interval_s;/**< R: status publication interval, s, 0.1..10 */
	/* [test] */
	int test_hooks;          /**< enable the SIGUSR2 RT-stall hook (tests only) */
	double test_build_delay_ms; /**< added to each stream's pipeline build, ms (tests only) */
	/* command line only */
	int live;                /**< --live: one line per device per second on stdout */
	/* the first environment variable its key refused ("$HAV_TOPIC_PREFIX: ..."), "" none;
	 * cleared when the file or an option sets that key (hav_config_env_check) */
	char env_refused[320];
	int env_refused_key;     /**< its key's index in the table */
} hav_config;

/** What a key's value is (how the text of the file is read into its field). */
enum hav_config_type {
	HAV_CONF_STRING, /**< 1..hi characters (0..hi with HAV_CONF_EMPTY_OK), into char[] */
	HAV_CONF_INT,    /**< decimal integer lo..hi, into int */
	HAV_CONF_UINT,   /**< decimal integer lo..hi, into unsigned */
	HAV_CONF_U64,    /**< decimal unsigned integer, into unsigned long long */
	HAV_CONF_NUMBER, /**< finite number lo..hi, into double */
	HAV_CONF_BOOL,   /**< true|yes|on|1 or false|no|off|0, into int 1 or 0 */
	HAV_CONF_CHOICE, /**< one of choices[], its value into int */
	HAV_CONF_OCTAL,  /**< octal file mode lo..hi, into unsigned */
	HAV_CONF_CLOCK,  /**< local time H:MM or HH:MM, minutes after midnight (0..1439) into int */
};

/** Flags of a key. */
enum {
	HAV_CONF_RELOAD = 1,   /**< re-read on SIGHUP (hav_config_apply_reloadable) */
	HAV_CONF_EMPTY_OK = 2, /**< STRING: "" is a value */
};

/** One name of a CHOICE key and the value it stores; a later name with an earlier value is
 *  an alias (accepted, not listed). */
typedef struct hav_config_choice {
	const char *name;
	int value;
} hav_config_choice;

/** One configuration key: the table of these in config.c drives parsing, defaults, reload
 *  and the test that holds systemd/havd.conf and man/havd.conf.5 to it. */
typedef struct hav_config_key {
	const char *section;   /**< "daemon", "dds", ... */
	const char *name;      /**< key within the section */
	enum hav_config_type type;
	size_t offset, size;   /**< the field of hav_config it sets */
	double lo, hi;         /**< range (INT, UINT, NUMBER, OCTAL); STRING: hi = longest */
	const hav_config_choice *choices; /**< CHOICE: the names, ended by {NULL, 0} */
	const char *word;      /**< INT, NUMBER: a word standing for word_value, or NULL */
	double word_value;
	/** Extra rule, run after the type's parse: 0, or -EINVAL with "key: problem" in err. */
	int (*check)(const char *key, const char *value, char *err, size_t errlen);
	const char *rule;      /**< the form check wants, or NULL for the type's */
	const char *def;       /**< default as the file writes it; "" = empty */
	const char *env;       /**< environment variable overriding the default, or NULL */
	unsigned flags;        /**< HAV_CONF_RELOAD, HAV_CONF_EMPTY_OK */
	const char *doc;       /**< what it means, one line */
} hav_config_key;

/**
 * The key table.
 * @param n  receives the number of keys
 * @return the first of n keys, in file order (sections grouped)
 */
const hav_config_key *hav_config_keys(size_t *n);

/**
 * The key of a section, or NULL.
 * @param section  section name
 * @param key      key name
 */
const hav_config_key *hav_config_key_find(const char *section, const char *key);

/** "string", "integer", "number", "boolean", "choice", "octal" or "time". */
const char *hav_config_type_name(enum hav_config_type t);

/**
 * The expected form of a key's value, as the man page writes it ("0.2 to 20",
 * "auto, off or force", "0 to 232, or default").
 * @param k    a key of the table
 * @param buf  receives the text (truncated to n - 1 characters)
 * @return buf
 */
const char *hav_config_key_form(const hav_config_key *k, char *buf, size_t n);

/** Every key's default (the table's), then over them the environment variables of the
 *  table (HAV_STATE_DIR, HAV_RUNTIME_DIR, HAV_TOPIC_PREFIX); a variable whose value the key
 *  refuses leaves the default and is noted in env_refused (hav_config_env_check). */
void hav_config_default(hav_config *c);
/**
 * Whether an environment variable the configuration would use holds a value its key refuses
 * (one the file or an option overrides is not used): havd refuses to start on it, as every
 * client does, where the default would put a test's or a second site's havd on the
 * production state or topics.
 * @param err  "$HAV_TOPIC_PREFIX: topic_prefix: \"...\" is not ..."
 * @return 0, or -EINVAL (exit 2)
 */
int hav_config_env_check(const hav_config *c, char *err, size_t errlen);

/**
 * Read an INI file over c (keys not in the file keep their value); c is unchanged on failure.
 * Read as every client's file is (hav_ini_parse_file, inifile.h): a regular file or a link to
 * one, never a FIFO or a device waited on, so that a SIGHUP reload cannot hold havd's main
 * loop; a NUL byte and a continuation line (an indented line after a key, which libinih's
 * INI_ALLOW_MULTILINE would read as that key's value again) are refused.
 * @param path  file name
 * @param err   receives "FILE:LINE: key: problem (expected ...)", "FILE:LINE: a continuation
 *              line ...", "FILE:LINE: a NUL byte ...", "FILE: a FIFO, not a regular file",
 *              "FILE:LINE: cannot read: ..." on failure
 * @return 0, or -EINVAL (bad content, not a regular file, cannot open or read: exit 2)
 */
int hav_config_load(hav_config *c, const char *path, char *err, size_t errlen);

/**
 * Set one key as the file would (also used by tests).
 * @param section  "daemon", "dds", ...
 * @param key      key name
 * @param value    text value
 * @param err      receives "key: problem (expected ...)"
 * @return 0 or -EINVAL
 */
int hav_config_set(hav_config *c, const char *section, const char *key, const char *value,
		   char *err, size_t errlen);

/**
 * A device's declared vibration emission from a [operators] declared list.
 * @param list       "DEVICE=AHV[, DEVICE=AHV ...]" (AHV m/s^2, finite, 0..1000), or ""
 * @param device_id  the device looked up (NULL: only check the list)
 * @param ahv        receives the value when found
 * @param err        receives "declared: problem" when the list is bad (may be NULL)
 * @return 1 found, 0 not in the list, -EINVAL bad list
 */
int hav_config_declared(const char *list, const char *device_id, double *ahv, char *err,
			size_t errlen);

/** Longest tool model, characters (Partial.tool_model's bound). */
#define HAV_CONFIG_MODEL_MAX 63

/**
 * A device's model from a [operators] models list.
 * @param list       "DEVICE=MODEL[, DEVICE=MODEL ...]" (MODEL: hav_model_valid, 1..63 chars;
 *                   spaces around an entry, its device and its model are trimmed), or ""
 * @param device_id  the device looked up (NULL: only check the list)
 * @param model      receives the model when found (may be NULL when device_id is)
 * @param err        receives "models: problem" when the list is bad (may be NULL)
 * @return 1 found, 0 not in the list, -EINVAL bad list
 */
int hav_config_model(const char *list, const char *device_id, char model[HAV_CONFIG_MODEL_MAX + 1],
		     char *err, size_t errlen);

/** Copy the reloadable settings (marked R) from src into dst. */
void hav_config_apply_reloadable(hav_config *dst, const hav_config *src);

/** "off", "passive", "adaptive", "manual": 1 when mode is one of them. */
int hav_config_mode_ok(const char *mode);

/** Operator modes of the absorber (the names of hav_config_mode_ok, in that order). */
enum hav_abs_mode { HAV_ABS_OFF = 0, HAV_ABS_PASSIVE = 1, HAV_ABS_ADAPTIVE = 2, HAV_ABS_MANUAL = 3 };

/** The enum hav_abs_mode of a name, or -1. */
int hav_config_mode_parse(const char *mode);

/** Name of an enum hav_abs_mode ("?" when out of range). */
const char *hav_config_mode_name(int mode);

#endif
