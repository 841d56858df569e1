// SPDX-License-Identifier: MIT
// havweb's shared page code: formatting, DOM helpers (text only: nothing from the API is
// ever parsed as HTML), fetching, the live event stream with its reconnecting banner, and
// sortable tables keyed by row id so that rows are updated in place.
'use strict';

const HAV = (() => {
	/** An element with a class and a text (textContent: a hostile string stays text). */
	function el(tag, cls, text) {
		const e = document.createElement(tag);
		if (cls)
			e.className = cls;
		if (text !== undefined)
			e.textContent = text;
		return e;
	}

	/** Set a node's text only when it changed (no needless layout, no flicker). */
	function setText(node, text) {
		if (node.textContent !== text)
			node.textContent = text;
	}

	/** A number with d decimals; null, undefined or not finite: an en dash. */
	function fmt(v, d) {
		return typeof v === 'number' && isFinite(v) ? v.toFixed(d) : '–';
	}

	/** A duration in s as "2 h 05 min", "35 s"; null (infinite): "never"; <= 0: "reached". */
	function dur(s) {
		if (typeof s !== 'number' || !isFinite(s))
			return 'never';
		if (s <= 0)
			return 'reached';
		if (s < 60)
			return Math.round(s) + ' s';
		const m = Math.round(s / 60);
		if (m < 60)
			return m + ' min';
		return Math.floor(m / 60) + ' h ' + String(m % 60).padStart(2, '0') + ' min';
	}

	/** The age of a value as "0.3 s", "12 s", "4 min". */
	function age(s) {
		if (typeof s !== 'number' || !isFinite(s))
			return '–';
		if (s < 10)
			return s.toFixed(1) + ' s';
		if (s < 120)
			return Math.round(s) + ' s';
		return Math.round(s / 60) + ' min';
	}

	/** A 401 of the API: this havweb lets only logged-in users read ([http] read), and the
	 *  session ended: to the login page. */
	function toLogin(r) {
		if (r.status === 401)
			location.href = '/login';
		return r.status === 401;
	}

	/** GET a JSON document of the API. */
	async function getJSON(url) {
		const r = await fetch(url, { cache: 'no-store', credentials: 'same-origin' });
		toLogin(r);
		if (!r.ok)
			throw new Error(url + ': HTTP ' + r.status);
		return r.json();
	}

	/**
	 * The live stream: onEvent(obj) for every event, onOpen() whenever the stream (re)opens,
	 * so that the page fetches what it missed. While the stream is down the banner shows;
	 * EventSource reconnects by itself, and a stream the browser gave up on is opened anew.
	 */
	function live(onEvent, onOpen) {
		const banner = document.getElementById('banner');
		let es = null, retry = null;

		function down() {
			banner.hidden = false;
			document.body.classList.add('offline');
		}
		function connect() {
			retry = null;
			es = new EventSource('/api/events');
			es.onopen = () => {
				banner.hidden = true;
				document.body.classList.remove('offline');
				onOpen();
			};
			es.onmessage = (e) => {
				let o;
				try {
					o = JSON.parse(e.data);
				} catch (err) {
					return;
				}
				onEvent(o);
			};
			es.onerror = () => {
				down();
				if (es.readyState === EventSource.CLOSED && !retry) {
					es.close();
					retry = setTimeout(connect, 1000);
					/* refused (401: the session ended where only users read)? */
					fetch('/api/events', { method: 'HEAD', credentials: 'same-origin' })
						.then(toLogin, () => false);
				}
			};
		}
		connect();
	}

	/**
	 * A table whose rows are keyed by id and updated in place.
	 * cols: [{k, label, text(row) -> string, cls?(row) -> class, num?, sort?(row) -> value,
	 *         link?(row) -> href}]
	 * Headers are buttons (keyboard: Tab, Enter/Space) that sort; aria-sort says how.
	 */
	function Table(table, cols, opts) {
		const thead = table.tHead.rows[0], tbody = table.tBodies[0];
		const rows = new Map();
		let sortKey = (opts && opts.sortKey) || cols[0].k;
		let sortDir = (opts && opts.sortDir) || 1;
		let filter = '';

		cols.forEach((c) => {
			const th = el('th');
			th.scope = 'col';
			if (c.num)
				th.className = 'num';
			const b = el('button', '', c.label);
			b.type = 'button';
			b.addEventListener('click', () => {
				sortDir = sortKey === c.k ? -sortDir : 1;
				sortKey = c.k;
				resort();
			});
			th.appendChild(b);
			th.dataset.k = c.k;
			thead.appendChild(th);
		});

		function key(c, d) {
			const v = c.sort ? c.sort(d) : d[c.k];
			return v === null || v === undefined ? '' : v;
		}
		function cmp(a, b) {
			const c = cols.find((x) => x.k === sortKey);
			const x = key(c, a.data), y = key(c, b.data);
			if (typeof x === 'number' && typeof y === 'number')
				return (x - y) * sortDir;
			return String(x).localeCompare(String(y)) * sortDir;
		}
		function resort() {
			for (const th of thead.cells)
				th.setAttribute('aria-sort', th.dataset.k === sortKey ?
					(sortDir > 0 ? 'ascending' : 'descending') : 'none');
			const list = [...rows.values()].sort(cmp);
			list.forEach((r) => tbody.appendChild(r.tr));
		}
		function matches(r) {
			return !filter || r.tr.textContent.toLowerCase().includes(filter);
		}
		function fill(r) {
			cols.forEach((c, i) => {
				const td = r.tr.cells[i];
				const t = c.text(r.data);
				if (c.link) {
					const a = td.firstChild;
					setText(a, t);
					const h = c.link(r.data);
					if (a.getAttribute('href') !== h)
						a.setAttribute('href', h);
				} else {
					setText(td, t);
				}
				const cls = (c.num ? 'num ' : '') + 'c-' + c.k +
					(c.cls ? ' ' + c.cls(r.data) : '');
				if (td.className !== cls)
					td.className = cls;
			});
			r.tr.hidden = !matches(r);
		}
		return {
			/** Insert or update the row of d (d.id its key). */
			put(d) {
				let r = rows.get(d.id);
				const isNew = !r;
				if (isNew) {
					r = { tr: el('tr'), data: d };
					r.tr.dataset.id = d.id;
					cols.forEach((c) => {
						const td = el(c.k === cols[0].k ? 'th' : 'td');
						if (td.tagName === 'TH')
							td.scope = 'row';
						if (c.link)
							td.appendChild(el('a'));
						r.tr.appendChild(td);
					});
					rows.set(d.id, r);
				}
				r.data = d;
				const a = typeof d.age_s === 'number' ? d.age_s : 0;
				r.t0 = performance.now() / 1000 - a;
				fill(r);
				if (isNew)
					resort();
			},
			/** Rows not in ids are removed (a full refresh). */
			keepOnly(ids) {
				for (const [id, r] of rows)
					if (!ids.has(id)) {
						r.tr.remove();
						rows.delete(id);
					}
			},
			/** Refresh the cells that depend on time (ages) from each row's own clock. */
			tick() {
				const now = performance.now() / 1000;
				for (const r of rows.values()) {
					r.data.age_s = now - r.t0;
					fill(r);
				}
			},
			setFilter(f) {
				filter = f.trim().toLowerCase();
				for (const r of rows.values())
					r.tr.hidden = !matches(r);
			},
			size() {
				return rows.size;
			},
			visible() {
				return [...rows.values()].filter((r) => !r.tr.hidden).length;
			},
			resort,
		};
	}

	/** The "table full" note under a table (the server's not_shown count). */
	function fullNote(doc, what) {
		const p = document.getElementById('full');
		if (doc.not_shown > 0) {
			p.textContent = doc.not_shown + ' ' + what + ' not shown: havweb holds ' + doc.max +
				' at most.';
			p.hidden = false;
		} else {
			p.hidden = true;
		}
	}

	return { el, setText, fmt, dur, age, toLogin, getJSON, live, Table, fullNote };
})();
