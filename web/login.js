// SPDX-License-Identifier: MIT
// The login page: POST /login with the form, then back to the alerts; POST /logout with the
// session's CSRF token (from /api/session).
'use strict';

(() => {
	const form = document.getElementById('login');
	const who = document.getElementById('who');
	const out = document.getElementById('logout');

	async function show() {
		const r = await fetch('/api/session', { credentials: 'same-origin' });
		const s = await r.json();
		out.hidden = !s.user;
		if (s.read === 'logged_in')
			document.getElementById('who-reads').textContent =
				'Log in to read: this havweb shows people\'s exposure to its users only; ' +
				'a supervisor also acknowledges alerts.';
		who.textContent = s.user ? 'Logged in as ' + s.user + ' (' + s.role + ').'
			: s.logins ? 'Not logged in.' : 'Logins are off: havweb has no user file.';
		return s;
	}
	form.addEventListener('submit', async (e) => {
		e.preventDefault();
		who.textContent = 'Logging in…';
		const r = await fetch('/login', {
			method: 'POST', credentials: 'same-origin',
			body: new URLSearchParams(new FormData(form)),
		});
		document.getElementById('password').value = '';
		if (r.ok) {
			location.href = '/alerts';
			return;
		}
		const d = await r.json().catch(() => ({}));
		who.textContent = 'Not logged in: ' + (d.error || r.status) + '.';
	});
	out.addEventListener('click', async () => {
		const s = await show();
		await fetch('/logout', {
			method: 'POST', credentials: 'same-origin',
			headers: { 'X-CSRF-Token': s.csrf || '' },
		});
		show();
	});
	show();
})();
