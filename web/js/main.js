// Picks the view from the URL: /?session=<id>[&hz=N] (live), /?compare[=id,id,id] (compare),
// /?studies[=<id>] (studies, with one selected), otherwise the sessions list with the
// new-session form.

import { renderSessionsView } from './sessions_view.js';
import { renderLiveView } from './live_view.js';
import { renderCompareView } from './compare_view.js';
import { renderStudiesView } from './studies_view.js';

const params = new URLSearchParams(location.search);
const app = document.getElementById('app');

function markNav(name) {
  for (const link of document.querySelectorAll('[data-nav]')) link.classList.toggle('active', link.dataset.nav === name);
}

if (params.has('session')) {
  markNav('sessions');
  renderLiveView(app, params.get('session'), params.get('hz'));
} else if (params.has('compare')) {
  markNav('compare');
  renderCompareView(app, params.get('compare'));
} else if (params.has('studies')) {
  markNav('studies');
  renderStudiesView(app, params.get('studies'));
} else {
  markNav('sessions');
  renderSessionsView(app);
}
