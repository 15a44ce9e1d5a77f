// A Foxglove WebSocket client for tests: @foxglove/ws-protocol's FoxgloveClient over the
// `ws` package (as Foxglove's own Node tools use it), recording what the server sends,
// with bounded waits.
import wsProtocol from '@foxglove/ws-protocol';
import WebSocket from 'ws';

const { FoxgloveClient } = wsProtocol;  // a CommonJS package

// Opens ws://127.0.0.1:PORT/foxglove?QUERY and resolves once serverInfo has arrived.
// `path` '/' for the --foxglove-listen port.
export async function openFoxglove(server, query = '', { protocols = [FoxgloveClient.SUPPORTED_SUBPROTOCOL], path = '/foxglove' } = {}) {
  const ws = new WebSocket(`ws://127.0.0.1:${server.port}${path}${query ? `?${query}` : ''}`, protocols);
  const client = new FoxgloveClient({ ws });
  const fox = {
    ws, client,
    serverInfo: null,
    channels: new Map(),        // id -> channel, while advertised
    unadvertised: [],
    statuses: [],
    times: [],                  // BigInt ns, in arrival order
    parameterValues: [],
    messages: [],               // {subscriptionId, timestamp, json, received, clock}
    subscriptions: new Map(),   // subscription id -> channel
    closed: false,
    topic(name) { return [...fox.channels.values()].find((c) => c.topic === name); },
    subscribe(topic) {
      const channel = fox.topic(topic);
      if (!channel) throw new Error(`no channel ${topic} advertised`);
      const id = client.subscribe(channel.id);
      fox.subscriptions.set(id, channel);
      return id;
    },
    on(topic) { return fox.messages.filter((m) => m.topic === topic); },
    close() {
      if (fox.closed) return Promise.resolve();
      return new Promise((resolve) => { ws.once('close', resolve); client.close(); });
    },
  };
  client.on('serverInfo', (info) => { fox.serverInfo = info; });
  client.on('advertise', (channels) => { for (const c of channels) fox.channels.set(c.id, c); });
  client.on('unadvertise', (ids) => { for (const id of ids) { fox.channels.delete(id); fox.unadvertised.push(id); } });
  client.on('status', (s) => { fox.statuses.push(s); });
  client.on('time', (t) => { fox.times.push(t.timestamp); });
  client.on('parameterValues', (p) => { fox.parameterValues.push(p); });
  client.on('message', ({ subscriptionId, timestamp, data }) => {
    const channel = fox.subscriptions.get(subscriptionId);
    const text = new TextDecoder().decode(data);
    // clock: the latest Time before it (what Foxglove stamps a message with on receipt).
    fox.messages.push({ subscriptionId, topic: channel?.topic, timestamp, json: JSON.parse(text), received: performance.now(), clock: fox.times.at(-1) });
  });
  ws.on('close', () => { fox.closed = true; });
  await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('no serverInfo within 5 s')), 5000);
    client.on('serverInfo', () => { clearTimeout(timer); resolve(); });
    ws.once('unexpected-response', (req, res) => {
      clearTimeout(timer);
      reject(Object.assign(new Error(`upgrade refused: ${res.statusCode}`), { statusCode: res.statusCode }));
    });
    ws.once('error', (e) => { clearTimeout(timer); reject(e); });
  });
  return fox;
}
