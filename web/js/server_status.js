// The header badge: whether the server answers, and what the live socket is doing.

const badge = () => document.getElementById('connection');

export function showStatus(state, text) {
  const node = badge();
  if (!node) return;
  node.dataset.state = state; // ok | warn | bad | unknown
  if (node.textContent !== text) node.textContent = text;
}
