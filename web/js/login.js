// The login page: the user pastes an API token, kept in this browser session only.
import { apiJson, token } from './api.js';
import { h } from './dom.js';

export async function loginView(main, route) {
  const input = h('input', { id: 'token', type: 'password', autocomplete: 'off', required: true, 'aria-describedby': 'token-help' });
  const message = h('p.error', { role: 'alert' }, route.refused ? 'The server refused that token; paste another one.' : '');
  const form = h('form.card.login', {
    onsubmit: async (e) => {
      e.preventDefault();
      token.set(input.value.trim());
      try {
        await apiJson('/api/v1/jobs?limit=1');
      } catch (err) {
        message.textContent = err.status === 401 ? 'The server refused that token; paste another one.' : err.message;
        return;
      }
      route.signedIn();
    },
  },
  h('label', { for: 'token' }, 'API token'),
  input,
  h('p.muted', { id: 'token-help' }, 'An administrator creates it with ', h('code', {}, 'magalignd user add NAME'),
    '. It is kept in this browser tab until you log out or close it.'),
  message,
  h('button', { type: 'submit' }, 'Sign in'));
  main.append(h('h1', {}, 'Sign in'), h('p', {}, 'This magalignd asks for an API token.'), form);
  input.focus();
}
