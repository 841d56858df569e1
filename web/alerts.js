// SPDX-License-Identifier: MIT
// The alerts page: every alert's latest state, newest change first, updated in place.
'use strict';

(() => {
	const { el, setText, fmt, getJSON, live, fullNote } = HAV;
	const tbody = document.querySelector('#alerts tbody');
	const empty = document.getElementById('empty');
	const rows = new Map();
	const keys = ['severity', 'kind', 'state', 'who', 'day', 'message', 'value', 'changed'];

	function when(ns) {
		if (!ns)
			return '–';
		const d = new Date(ns / 1e6);
		return d.toLocaleString();
	}
	function put(a) {
		let r = rows.get(a.id);
		if (!r) {
			const tr = el('tr');
			const c = {};
			keys.forEach((k) => { c[k] = el('td', 'c-' + k); tr.appendChild(c[k]); });
			c.message.classList.add('wrap');
			c.value.classList.add('num');
			tr.dataset.id = a.id;
			r = { tr, c, changed: 0 };
			rows.set(a.id, r);
		}
		const c = r.c;
		setText(c.severity, a.severity);
		c.severity.className = 'c-severity sev-' + a.severity;
		setText(c.kind, a.kind.replace(/_/g, ' '));
		setText(c.state, a.state);
		c.state.className = 'c-state state-' + a.state;
		setText(c.who, a.operator || a.device || '–');
		setText(c.day, a.day);
		setText(c.message, a.message);
		setText(c.value, fmt(a.value, 3) + ' / ' + fmt(a.threshold, 3));
		setText(c.changed, when(a.changed_ns));
		const moved = !r.tr.parentNode || r.changed !== a.changed_ns;
		r.changed = a.changed_ns;
		if (moved) {
			/* newest change first: the row moves, the others stay */
			const after = [...tbody.rows].find((tr) => tr !== r.tr &&
				rows.get(tr.dataset.id).changed <= r.changed);
			tbody.insertBefore(r.tr, after || null);
		}
		empty.hidden = rows.size > 0;
	}
	async function refresh() {
		try {
			const doc = await getJSON('/api/alerts');
			doc.alerts.forEach(put);
			fullNote(doc, 'alerts');
		} catch (e) {
			/* shown by the banner */
		}
	}
	live((ev) => { if (ev.type === 'alert') put(ev.alert); }, refresh);
	refresh();
})();
