// SPDX-License-Identifier: MIT
// The history page: a person's days from havfleet's record store (/api/history), with the
// same query as a CSV download, and a place for the PDF report.
'use strict';

(() => {
	const { el, setText, fmt, dur, getJSON } = HAV;
	const form = document.getElementById('query');
	const inputs = ['operator', 'from', 'to'].map((k) => document.getElementById(k));
	const status = document.getElementById('status');
	const tbody = document.querySelector('#history tbody');
	const downloads = document.getElementById('downloads');
	const csv = document.getElementById('csv'), pdf = document.getElementById('pdf');
	const full = document.getElementById('full');

	/* The query of the page's address, without empty fields. */
	function query() {
		const p = new URLSearchParams(location.search), q = new URLSearchParams();
		inputs.forEach((i) => {
			const v = p.get(i.name) || '';
			i.value = v;
			if (v)
				q.set(i.name, v);
		});
		return q;
	}
	function tools(d) {
		const ul = el('ul', 'tools-list');
		d.tools.forEach((t) => ul.appendChild(el('li', '', t.device +
			(t.model ? ' (' + t.model + ')' : '') + ': ' + fmt(t.ahv, 2) +
			' m/s², ' + dur(t.trigger_time_s) + ', ' + fmt(t.a8, 3) +
			(t.amendment ? ' (amendment ' + t.amendment + ')' : ''))));
		if (d.tools_total > d.tools.length)
			ul.appendChild(el('li', 'muted', '+' + (d.tools_total - d.tools.length) + ' more'));
		return ul;
	}
	function row(d) {
		const tr = el('tr');
		tr.dataset.day = d.day;
		const th = el('th', 'c-day', d.day);
		th.scope = 'row';
		tr.append(th, el('td', 'num c-a8', fmt(d.a8, 3)), el('td', 'num c-points', fmt(d.points, 0)),
			el('td', 'c-status st-' + d.status, d.status.replace(/_/g, ' ')));
		const tc = el('td', 'c-tools wrap');
		tc.appendChild(tools(d));
		tr.append(tc, el('td', 'c-record ' + (d.sealed ? 'sealed' : 'live'),
			d.sealed ? 'sealed (#' + d.seal_seq + ')' : 'live'),
			el('td', 'num c-amendment', d.amendment ? String(d.amendment) : 'none'));
		return tr;
	}
	async function known() {
		try {
			const doc = await getJSON('/api/operators');
			const list = document.getElementById('known');
			[...new Set(doc.operators.map((o) => o.id))].sort().forEach((id) => {
				const o = el('option');
				o.value = id;
				list.appendChild(o);
			});
		} catch (e) {
			/* suggestions only */
		}
	}
	async function show(q) {
		setText(status, 'Loading the days of ' + q.get('operator') + '…');
		const r = await fetch('/api/history?' + q, { cache: 'no-store', credentials: 'same-origin' });
		if (HAV.toLogin(r))
			return;
		const doc = await r.json().catch(() => ({}));
		if (!r.ok) {
			setText(status, 'No history: ' + (doc.error || 'HTTP ' + r.status) + '.');
			return;
		}
		tbody.replaceChildren(...doc.days.map(row));
		const range = (doc.from || 'the first day') + ' to ' + (doc.to || 'the last');
		setText(status, doc.days.length ? doc.days.length + ' day' +
			(doc.days.length > 1 ? 's' : '') + ' of ' + doc.operator + ', ' + range + '.' :
			'No day of ' + doc.operator + ' in the record store, ' + range + '.');
		full.hidden = !(doc.not_shown > 0);
		if (doc.not_shown > 0)
			full.textContent = doc.not_shown + ' older days not shown: narrow the range (' +
				doc.max + ' at most).';
		csv.href = '/api/history.csv?' + q;
		pdf.href = '/api/history.pdf?' + q;
		downloads.hidden = false;
		/* the report is drawn when asked for (one A4 page a day): only where there are days */
		pdf.hidden = !doc.days.length;
	}
	form.addEventListener('submit', (e) => {
		/* the form's own GET, without its empty fields */
		e.preventDefault();
		if (!form.reportValidity())
			return;
		const q = new URLSearchParams();
		inputs.forEach((i) => { if (i.value) q.set(i.name, i.value); });
		history.pushState(null, '', '/history?' + q);
		show(q).catch(() => setText(status, 'havweb did not answer.'));
	});
	window.addEventListener('popstate', () => {
		const q = query();
		if (q.get('operator'))
			show(q).catch(() => setText(status, 'havweb did not answer.'));
	});
	known();
	const q = query();
	if (q.get('operator'))
		show(q).catch(() => setText(status, 'havweb did not answer.'));
})();
