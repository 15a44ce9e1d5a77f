// Picks the view from the URL: /?session=<id>[&hz=N] (live), /?compare[=id,id,id] (compare),
// /?studies[=<id>] (studies, with one selected), otherwise the sessions list with the
// new-session form.

// Each view is loaded when its URL asks for it: the sessions list needs neither three.js
// nor uPlot, so it does not wait for them to load and compile.
const params = new URLSearchParams(location.search);
const app = document.getElementById('app');

function markNav(name) {
  for (const link of document.querySelectorAll('[data-nav]')) link.classList.toggle('active', link.dataset.nav === name);
}

if (params.has('session')) {
  markNav('sessions');
  import('./live_view.js').then((m) => m.renderLiveView(app, params.get('session'), params.get('hz')));
} else if (params.has('compare')) {
  markNav('compare');
  import('./compare_view.js').then((m) => m.renderCompareView(app, params.get('compare')));
} else if (params.has('studies')) {
  markNav('studies');
  import('./studies_view.js').then((m) => m.renderStudiesView(app, params.get('studies')));
} else {
  markNav('sessions');
  import('./sessions_view.js').then((m) => m.renderSessionsView(app));
}
