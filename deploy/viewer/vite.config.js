// Builds the replay page as one self-contained index.html: the bundle is inlined, because a
// browser refuses module scripts loaded from file:// (an inline one runs). The run's data stays
// in run-data.js beside it (a classic script, which file:// allows). deploy/view.sh runs it.
import { defineConfig } from 'vite';

function inlineBundle() {
  return {
    name: 'sprr-inline-bundle',
    enforce: 'post',
    generateBundle(_options, bundle) {
      const html = Object.values(bundle).find((f) => f.fileName.endsWith('.html'));
      if (!html) return;
      let source = String(html.source);
      for (const [name, file] of Object.entries(bundle)) {
        if (file.type === 'chunk') {
          const tag = new RegExp(`<script type="module"[^>]*src="[^"]*${name}"[^>]*></script>`);
          // A "</script" inside the code would end the inline script early.
          const code = file.code.replace(/<\/script/gi, '<\\/script');
          source = source.replace(tag, () => `<script type="module">${code}</script>`);
          delete bundle[name];
        } else if (name.endsWith('.css')) {
          const tag = new RegExp(`<link rel="stylesheet"[^>]*href="[^"]*${name}"[^>]*>`);
          source = source.replace(tag, () => `<style>${file.source}</style>`);
          delete bundle[name];
        }
      }
      html.source = source;
    },
  };
}

export default defineConfig({
  base: './',
  plugins: [inlineBundle()],
  build: {
    target: 'es2020',
    modulePreload: false,
    assetsInlineLimit: Number.MAX_SAFE_INTEGER,
    chunkSizeWarningLimit: 2000,
    emptyOutDir: true,
  },
  logLevel: 'warn',
});
