// SPDX-License-Identifier: MIT
// The alerts page: every alert's latest state, newest change first, updated in place.
'use strict';

(() => {
	const { el, setText, fmt, getJSON, live, fullNote } = HAV;
	const tbody = document.querySelector('#alerts tbody');
	const empty = document.getElementById('empty');
	const rows = new Map();
	const keys = ['severity', 'kind', 'state', 'who', 'day', 'message', 'value', 'changed',
		'action'];
	const note = document.getElementById('session');
	let session = { role: 'anonymous' };

	/* A supervisor's Acknowledge button for a raised alert; the server decides all the same. */
	function button(r, a) {
		const c = r.c.action;
		c.hidden = session.role !== 'supervisor';
		if (c.hidden || a.state !== 'raised') {
			c.replaceChildren();
			return;
		}
		if (c.firstChild)
			return;
		const b = el('button', 'ack', 'Acknowledge');
		b.type = 'button';
		const what = a.kind.replace(/_/g, ' ') + ' of ' + (a.operator || a.device || a.id);
		b.setAttribute('aria-label', 'Acknowledge ' + what);
		b.addEventListener('click', async () => {
			/* the server answers once havfleet's Alert sample says "acknowledged" (or
			 * after its wait): the note says which */
			b.disabled = true;
			setText(note, 'Acknowledging ' + what + '… waiting for havfleet to confirm.');
			let r2, d;
			try {
				r2 = await fetch('/api/ack', {
					method: 'POST', credentials: 'same-origin',
					headers: { 'X-CSRF-Token': session.csrf || '' },
					body: new URLSearchParams({ alert_id: a.id }),
				});
				d = await r2.json().catch(() => ({}));
			} catch (e) {
				r2 = null, d = {};
			}
			if (r2 && r2.ok && d.state === 'acknowledged') {
				setText(note, 'Acknowledged ' + what + ': havfleet confirmed (by ' +
					(d.ack_by || d.sender) + ').');
			} else {
				b.disabled = false;
				setText(note, 'Not acknowledged: ' + (d.error || (r2 ? 'HTTP ' + r2.status :
					'havweb did not answer')) + '.');
			}
		});
		c.appendChild(b);
	}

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
		setText(c.state, a.state === 'acknowledged' && a.ack_by ? 'acknowledged by ' + a.ack_by
			: a.state);
		c.state.className = 'c-state state-' + a.state;
		setText(c.who, a.operator || a.device || '–');
		setText(c.day, a.day);
		setText(c.message, a.message);
		setText(c.value, fmt(a.value, 3) + ' / ' + fmt(a.threshold, 3));
		setText(c.changed, when(a.changed_ns));
		button(r, a);
		r.a = a;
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
	async function who() {
		try {
			const res = await fetch('/api/session', { credentials: 'same-origin' });
			session = await res.json();
		} catch (e) {
			session = { role: 'anonymous' };
		}
		const sup = session.role === 'supervisor';
		document.querySelector('#alerts th.c-action').hidden = !sup;
		if (session.user)
			setText(note, 'Logged in as ' + session.user + ' (' + session.role + ')' +
				(sup ? ': Acknowledge a raised alert below.' : ': read-only.'));
		else if (session.logins === false)
			setText(note, 'Live list; read-only (this havweb has no user file).');
		rows.forEach((r) => { if (r.a) button(r, r.a); });
	}
	live((ev) => { if (ev.type === 'alert') put(ev.alert); }, refresh);
	who().then(refresh);
})();
