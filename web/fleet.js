// SPDX-License-Identifier: MIT
// The fleet page: one row per device, updated in place from the event stream.
'use strict';

(() => {
	const { fmt, age, setText, Table, getJSON, live, fullNote } = HAV;
	const cols = [
		{ k: 'id', label: 'Device', text: (d) => d.id,
		  link: (d) => '/device?id=' + encodeURIComponent(d.id) },
		{ k: 'source', label: 'Source', text: (d) => d.source || '–' },
		{ k: 'mode', label: 'Mode', text: (d) => d.mode || '–' },
		{ k: 'operator', label: 'Operator', text: (d) => d.operator || '–' },
		{ k: 'a8', label: 'A(8) m/s²', num: true, text: (d) => fmt(d.a8, 3),
		  cls: (d) => d.a8 >= 5 ? 'flag-bad' : d.a8 >= 2.5 ? 'sev-warning' : '' },
		{ k: 'ahv', label: 'a_hv now m/s²', num: true, text: (d) => fmt(d.ahv, 2) },
		{ k: 'f_op_hz', label: 'f_op Hz', num: true, text: (d) => fmt(d.f_op_hz, 1) },
		{ k: 'tuner', label: 'Tuner', sort: (d) => d.confidence,
		  text: (d) => d.confidence === null ? '–' :
			  Math.round(d.confidence * 100) + ' %' +
			  (typeof d.target_f_i_hz === 'number' ? ', f_I ' + fmt(d.target_f_i_hz, 1) + ' Hz' : '') +
			  (typeof d.pressure_pa === 'number' ? ', ' + fmt(d.pressure_pa, 0) + ' Pa' : '') },
		{ k: 'flags', label: 'Validity', sort: (d) => d.flags.length,
		  text: (d) => d.flags.length ? d.flags.join(' ') : 'ok',
		  cls: (d) => d.flags.length ? 'flag-bad' : 'flag-ok' },
		{ k: 'age_s', label: 'Age', num: true, text: (d) => age(d.age_s) },
	];
	const table = Table(document.getElementById('fleet'), cols);
	const empty = document.getElementById('empty'), count = document.getElementById('count');
	const filter = document.getElementById('filter');

	function counts() {
		empty.hidden = table.size() > 0;
		/* on every event: only a changed count is written */
		setText(count, table.visible() + ' of ' + table.size() + ' devices');
	}
	async function refresh() {
		try {
			const doc = await getJSON('/api/devices');
			const ids = new Set();
			doc.devices.forEach((d) => { ids.add(d.id); table.put(d); });
			table.keepOnly(ids);
			fullNote(doc, 'devices');
			counts();
		} catch (e) {
			/* the stream's banner says the server is gone; the next open refreshes */
		}
	}
	filter.addEventListener('input', () => { table.setFilter(filter.value); counts(); });
	live((ev) => {
		if (ev.type === 'device') {
			table.put(ev.device);
			counts();
		}
	}, refresh);
	setInterval(() => table.tick(), 1000);
	refresh();
})();
