apiVersion: v1
kind: Service
metadata:
  name: hetuav
  labels: {app.kubernetes.io/name: hetuav}
spec:
  selector: {app.kubernetes.io/name: hetuav}
  ports:
    - {name: http, port: 80, targetPort: http}
