// The dashboard: hash routes to views, the server-unreachable banner and the login page.
import { api, onApi, token } from './api.js';
import { h } from './dom.js';
import { jobsView } from './jobs.js';
import { submitView } from './submit.js';
import { jobView } from './job.js';
import { compareView } from './compare.js';
import { sweepsView } from './sweeps.js';
import { sweepView } from './sweep.js';
import { loginView } from './login.js';

const main = document.getElementById('main');
const banner = document.getElementById('banner');
const logout = document.getElementById('logout');

// #/jobs?state=running, #/submit, #/jobs/7, #/sweeps, #/sweeps/3, #/compare?ids=1,2, #/login
function parseRoute() {
  const [path, query] = location.hash.replace(/^#/, '').split('?');
  const params = new URLSearchParams(query || '');
  const parts = path.split('/').filter(Boolean);
  if (parts[0] === 'jobs' && parts[1]) return { view: 'jobs', render: jobView, id: Number(parts[1]), params };
  if (parts[0] === 'sweeps' && parts[1]) return { view: 'sweeps', render: sweepView, id: Number(parts[1]), params };
  const views = { jobs: jobsView, submit: submitView, sweeps: sweepsView, compare: compareView, login: loginView };
  const view = views[parts[0]] ? parts[0] : 'jobs';
  return { view, render: views[view], params };
}

let current = null;  // the AbortController of the view on screen

// After the login page took a token: the page the user wanted, or the jobs.
function signedIn() {
  if (parseRoute().view === 'login') location.hash = '#/jobs';
  else render();
}

function show(route) {
  route.signedIn = signedIn;
  current?.abort();
  const view = (current = new AbortController());
  for (const a of document.querySelectorAll('nav a'))
    a.toggleAttribute('aria-current', a.dataset.view === route.view && !route.id);
  logout.hidden = !token.get();
  main.replaceChildren();
  route.render(main, route, view.signal).catch((e) => {
    if (view.signal.aborted || e.status === 401 || e.status === 0) return;
    main.replaceChildren(h('h1', {}, 'Something went wrong'), h('p.error', {}, e.message));
  });
}

function render() {
  show(parseRoute());
  main.focus({ preventScroll: true });
}

// A 401 from any call: the login page, coming back to this route once signed in.
onApi({
  unauthorized: () => {
    const refused = !!token.get();
    token.clear();
    if (parseRoute().view !== 'login') show({ view: 'login', render: loginView, params: new URLSearchParams(), refused });
  },
  reachable: (ok) => (ok ? reachable() : unreachable()),
});

let retry = null;
function unreachable() {
  if (retry) return;
  banner.hidden = false;
  banner.replaceChildren(h('strong', {}, 'The server cannot be reached. '),
    `magalignd at ${location.host} does not answer; retrying every 3 s.`);
  retry = setInterval(() => api('/api/v1/health').catch(() => {}), 3000);
}
function reachable() {
  if (!retry) return;
  clearInterval(retry);
  retry = null;
  banner.hidden = true;
  render();
}

logout.addEventListener('click', () => {
  token.clear();
  if (parseRoute().view === 'login') render();
  else location.hash = '#/login';
});
// The address's hash is the route: the skip link moves the focus without changing it.
document.querySelector('.skip').addEventListener('click', (e) => {
  e.preventDefault();
  main.focus();
});
window.addEventListener('hashchange', render);
show(parseRoute());  // the focus stays at the start of the page: the skip link comes first
