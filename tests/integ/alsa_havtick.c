// SPDX-License-Identifier: MIT
// Test device for havacq: an alsa-lib capture PCM (ioplug) paced by CLOCK_MONOTONIC like a
// sound card, that overruns like one when its reader falls a buffer behind.
//
// alsa-lib's own null PCM is never paced and never overruns, so a test that must see a real
// xrun through the library's state machine (snd_pcm_readi returning -EPIPE, snd_pcm_recover)
// puts the file plugin (its infile gives the samples) over this one:
//
//   pcm_type.havtick { lib "/path/to/libasound_module_pcm_havtick.so" }
//   pcm.cap { type file  slave.pcm { type havtick }  file "/dev/null"  infile "in.raw" }
//
// It delivers silence at the negotiated rate; frames are "captured" from snd_pcm_start on at
// rate x (now - start). A wake-up per period comes from a timerfd (the poll descriptor).
#include <errno.h>
#include <poll.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include <alsa/asoundlib.h>
#include <alsa/pcm_external.h>

typedef struct havtick {
	snd_pcm_ioplug_t io;
	int tfd;
	uint64_t t0;       /* CLOCK_MONOTONIC at start, ns */
	int running;
} havtick;

static uint64_t tick_now(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * UINT64_C(1000000000) + (uint64_t)ts.tv_nsec;
}

static uint64_t tick_elapsed(const havtick *t)
{
	return t->running ? (tick_now() - t->t0) * t->io.rate / UINT64_C(1000000000) : 0;
}

static int tick_arm(havtick *t, int on)
{
	uint64_t ns = on ? (uint64_t)t->io.period_size * UINT64_C(1000000000) / t->io.rate : 0;
	struct itimerspec its = {
		.it_interval = {(time_t)(ns / 1000000000u), (long)(ns % 1000000000u)},
		.it_value = {(time_t)(ns / 1000000000u), (long)(ns % 1000000000u)},
	};

	return timerfd_settime(t->tfd, 0, &its, NULL) < 0 ? -errno : 0;
}

static int tick_start(snd_pcm_ioplug_t *io)
{
	havtick *t = io->private_data;

	t->t0 = tick_now();
	t->running = 1;
	return tick_arm(t, 1);
}

static int tick_stop(snd_pcm_ioplug_t *io)
{
	havtick *t = io->private_data;

	t->running = 0;
	return tick_arm(t, 0);
}

static snd_pcm_sframes_t tick_pointer(snd_pcm_ioplug_t *io)
{
	havtick *t = io->private_data;
	uint64_t hw = tick_elapsed(t);

	/* the reader has fallen a whole buffer behind: the device overran */
	if (hw > (uint64_t)io->appl_ptr + io->buffer_size)
		return -EPIPE;
	return (snd_pcm_sframes_t)(hw % io->buffer_size);
}

static snd_pcm_sframes_t tick_transfer(snd_pcm_ioplug_t *io, const snd_pcm_channel_area_t *areas,
				       snd_pcm_uframes_t offset, snd_pcm_uframes_t size)
{
	snd_pcm_areas_silence(areas, offset, io->channels, size, io->format);
	return (snd_pcm_sframes_t)size;
}

static int tick_prepare(snd_pcm_ioplug_t *io)
{
	havtick *t = io->private_data;

	t->running = 0;
	return 0;
}

static int tick_poll_revents(snd_pcm_ioplug_t *io, struct pollfd *pfd, unsigned int nfds,
			     unsigned short *revents)
{
	havtick *t = io->private_data;
	uint64_t ticks;

	(void)nfds;
	/* consume the expirations; readable again at the next period */
	if (pfd[0].revents & POLLIN && read(t->tfd, &ticks, sizeof ticks) < 0 && errno != EAGAIN)
		return -errno;
	*revents = pfd[0].revents & POLLIN ? POLLIN : 0;
	return 0;
}

static int tick_close(snd_pcm_ioplug_t *io)
{
	havtick *t = io->private_data;

	close(t->tfd);
	free(t);
	return 0;
}

static const snd_pcm_ioplug_callback_t tick_callbacks = {
	.start = tick_start,
	.stop = tick_stop,
	.pointer = tick_pointer,
	.transfer = tick_transfer,
	.prepare = tick_prepare,
	.poll_revents = tick_poll_revents,
	.close = tick_close,
};

static int tick_constraints(snd_pcm_ioplug_t *io)
{
	static const unsigned access[] = {SND_PCM_ACCESS_RW_INTERLEAVED};
	static const unsigned formats[] = {SND_PCM_FORMAT_S16_LE, SND_PCM_FORMAT_S24_LE,
					   SND_PCM_FORMAT_S24_3LE, SND_PCM_FORMAT_S32_LE,
					   SND_PCM_FORMAT_FLOAT_LE};
	int rc;

	if ((rc = snd_pcm_ioplug_set_param_list(io, SND_PCM_IOPLUG_HW_ACCESS, 1, access)) < 0 ||
	    (rc = snd_pcm_ioplug_set_param_list(io, SND_PCM_IOPLUG_HW_FORMAT,
						sizeof formats / sizeof formats[0], formats)) < 0 ||
	    (rc = snd_pcm_ioplug_set_param_minmax(io, SND_PCM_IOPLUG_HW_CHANNELS, 1, 16)) < 0 ||
	    (rc = snd_pcm_ioplug_set_param_minmax(io, SND_PCM_IOPLUG_HW_RATE, 1000, 192000)) < 0 ||
	    (rc = snd_pcm_ioplug_set_param_minmax(io, SND_PCM_IOPLUG_HW_PERIOD_BYTES, 64,
						  1 << 20)) < 0 ||
	    (rc = snd_pcm_ioplug_set_param_minmax(io, SND_PCM_IOPLUG_HW_PERIODS, 2, 1024)) < 0 ||
	    (rc = snd_pcm_ioplug_set_param_minmax(io, SND_PCM_IOPLUG_HW_BUFFER_BYTES, 256,
						  1 << 24)) < 0)
		return rc;
	return 0;
}

SND_PCM_PLUGIN_DEFINE_FUNC(havtick)
{
	snd_config_iterator_t i, next;
	havtick *t;
	int rc;

	(void)root;
	snd_config_for_each(i, next, conf) {
		snd_config_t *n = snd_config_iterator_entry(i);
		const char *id;
		if (snd_config_get_id(n, &id) < 0)
			continue;
		if (!strcmp(id, "comment") || !strcmp(id, "type") || !strcmp(id, "hint"))
			continue;
		SNDERR("havtick: unknown field %s", id);
		return -EINVAL;
	}
	if (stream != SND_PCM_STREAM_CAPTURE)
		return -EINVAL;
	if (!(t = calloc(1, sizeof *t)))
		return -ENOMEM;
	t->tfd = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
	if (t->tfd < 0) {
		free(t);
		return -errno;
	}
	t->io.version = SND_PCM_IOPLUG_VERSION;
	t->io.name = "havtune test capture (paced, overruns)";
	t->io.callback = &tick_callbacks;
	t->io.private_data = t;
	t->io.poll_fd = t->tfd;
	t->io.poll_events = POLLIN;
	t->io.mmap_rw = 0;
	if ((rc = snd_pcm_ioplug_create(&t->io, name, stream, mode)) < 0) {
		close(t->tfd);
		free(t);
		return rc;
	}
	if ((rc = tick_constraints(&t->io)) < 0) {
		snd_pcm_ioplug_delete(&t->io);
		return rc;
	}
	*pcmp = t->io.pcm;
	return 0;
}

SND_PCM_PLUGIN_SYMBOL(havtick);
