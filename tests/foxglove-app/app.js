// Renders Foxglove Studio's App (what its web build's entry point does) with the
// Foxglove WebSocket data source, an in-memory app configuration and a layout storage
// holding one layout: window.amsimLayout when the test set it before the page loaded
// (docs/foxglove-layout.json with SESSION_ID replaced), else the JSON at the URL in the
// `layout` query parameter. Exposes window.amsimApp for the test: {ready, error, layoutName}.
/* global React, ReactDOM */
(function main() {
  const studio = window;  // the bundle's exports (UMD, no module system): App, initI18n, ...
  const state = { ready: false, error: null, layoutName: 'amsim' };
  window.amsimApp = state;

  // IAppConfiguration: values in memory, with change listeners.
  function memoryConfiguration(defaults) {
    const values = new Map(Object.entries(defaults));
    const listeners = new Map();
    return {
      get: (key) => values.get(key),
      set: async (key, value) => {
        values.set(key, value);
        for (const cb of listeners.get(key) ?? []) cb(value);
      },
      addChangeListener: (key, cb) => { if (!listeners.has(key)) listeners.set(key, new Set()); listeners.get(key).add(cb); },
      removeChangeListener: (key, cb) => { listeners.get(key)?.delete(cb); },
    };
  }

  // ILayoutStorage over a Map per namespace, starting with the one layout.
  function memoryLayouts(layout) {
    const spaces = new Map();
    const space = (ns) => {
      if (!spaces.has(ns)) spaces.set(ns, new Map(layout ? [[layout.id, layout]] : []));
      return spaces.get(ns);
    };
    return {
      list: async (ns) => [...space(ns).values()],
      get: async (ns, id) => space(ns).get(id),
      put: async (ns, l) => { space(ns).set(l.id, l); return l; },
      delete: async (ns, id) => { space(ns).delete(id); },
      migrateUnnamespacedLayouts: async () => {},
      importLayouts: async () => {},
    };
  }

  async function start() {
    const params = new URLSearchParams(window.location.search);
    let layout;
    let data = window.amsimLayout;
    if (!data && params.get('layout')) {
      const response = await fetch(params.get('layout'));
      if (!response.ok) throw new Error(`layout ${params.get('layout')}: HTTP ${response.status}`);
      data = await response.json();
    }
    if (data) {
      const savedAt = new Date().toISOString();
      layout = {
        id: 'amsim-layout', name: state.layoutName, permission: 'CREATOR_WRITE',
        baseline: { data, savedAt }, working: undefined, syncInfo: undefined,
      };
    }
    // The app opens the layout its user profile names (localStorage, as the web app keeps it).
    if (layout) localStorage.setItem('studio.profile-data', JSON.stringify({ currentLayoutId: layout.id }));
    await studio.initI18n();
    const configuration = memoryConfiguration({});
    const element = React.createElement(studio.App, {
      deepLinks: [window.location.href],
      dataSources: [new studio.FoxgloveWebSocketDataSourceFactory()],
      appConfiguration: configuration,
      layoutStorage: memoryLayouts(layout),
      extensionLoaders: [],
      enableLaunchPreferenceScreen: false,
      enableGlobalCss: true,
    });
    ReactDOM.render(element, document.getElementById('root'));
    state.ready = true;
  }

  start().catch((e) => {
    state.error = String(e && e.stack ? e.stack : e);
    document.getElementById('root').textContent = `amsim Foxglove app page: ${state.error}`;
  });
})();
